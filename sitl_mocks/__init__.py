"""Mock PX4 and ArduPilot autopilots speaking the MAVLink mission protocol (pymavlink + stdlib only).

Modules: ``spec`` (what a vehicle is, cheap to import), ``config`` (the ``[mock_fleet]`` config table,
parsed into specs), ``vehicle`` (the protocol core, clock-driven, no I/O), ``faults`` (lossy links),
``memory`` (in-memory GCS end for tests), ``udp`` / ``runner`` (real UDP endpoints served by one thread).
This package file imports nothing so that configuration code can use ``sitl_mocks.spec`` and
``sitl_mocks.config`` without loading pymavlink.
"""
