"""Fleet uplink: upload, verify, download, clear and start missions on PX4 and ArduPilot over MAVSDK.

Public API (import from the modules; this file imports nothing, so that loading the configuration does
not load MAVSDK):

- ``gcs.uplink.fleet``: ``Fleet`` (async context manager, one MAVSDK instance for all vehicles),
  ``upload_fleet`` (sync convenience).
- ``gcs.uplink.options``: ``UploadOptions`` (timeouts, retries), parsed from ``[uplink]``.
- ``gcs.uplink.results``: ``VehicleResult``, ``Stage``, ``format_results``.
- ``gcs.uplink.errors``: ``UplinkError``, ``VehicleConnectError``, ``MissionUploadError``,
  ``MissionDownloadError``.
"""
