"""Fleet uplink: upload, verify, download, clear and start missions on PX4 and ArduPilot over MAVSDK.

Transfers use our own mission-protocol client (``protocol*``: sans-IO machines; ``direct``: run over
MAVSDK's MavlinkDirect plugin) unless ``[uplink] transfer = "mavsdk"``; see ``client`` and docs/uplink.md.

Public API (import from the modules; this file imports nothing, so that loading the configuration does
not load MAVSDK):

- ``gcs.uplink.fleet``: ``Fleet`` (async context manager, one MAVSDK instance for all vehicles; it may live
  long and take vehicles added after it opened).
- ``gcs.uplink.thread``: ``FleetThread`` (a ``Fleet`` on its own event loop in its own thread: the one way
  to run fleet operations from synchronous code or from another event loop).
- ``gcs.config.uplink``: ``UploadOptions`` (timeouts, retries), parsed from ``[uplink]``.
- ``gcs.uplink.results``: ``VehicleResult``, ``Stage``, ``format_results``, ``result_json``.
- ``gcs.uplink.links``: ``LinkState`` (a vehicle's link from its heartbeats, ``Fleet.links``).
- ``gcs.uplink.timing``: ``UploadTiming`` (where an upload's time went, ``Fleet.upload_timed``).
- ``gcs.uplink.errors``: ``UplinkError``, ``VehicleConnectError``, ``MissionUploadError``,
  ``MissionDownloadError``.
"""
