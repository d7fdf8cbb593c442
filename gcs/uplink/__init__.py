"""Fleet uplink: upload, verify, download, clear and start missions on PX4 and ArduPilot over MAVSDK.

Transfers use our own mission-protocol client (``protocol*``: sans-IO machines; ``direct``: run over
MAVSDK's MavlinkDirect plugin) unless ``[uplink] transfer = "mavsdk"``; see ``client`` and docs/uplink.md.

Public API (import from the modules; this file imports nothing, so that loading the configuration does
not load MAVSDK):

- ``gcs.uplink.fleet``: ``Fleet`` (async context manager, one MAVSDK instance for all vehicles),
  ``upload_fleet`` (sync convenience).
- ``gcs.config.uplink``: ``UploadOptions`` (timeouts, retries), parsed from ``[uplink]``.
- ``gcs.uplink.results``: ``VehicleResult``, ``Stage``, ``format_results``.
- ``gcs.uplink.errors``: ``UplinkError``, ``VehicleConnectError``, ``MissionUploadError``,
  ``MissionDownloadError``.
"""
