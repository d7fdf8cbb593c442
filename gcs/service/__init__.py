"""The command-post daemon (``sar-gcs serve``) and its Zenoh clients; the API is in ``docs/api.md``.

Split by concept:

* wire contract: ``protocol`` (key expressions, error codes, JSON), ``requests`` (query decoding);
* inputs: ``intake`` (sectors, no-fly zones, LKP, vehicles), ``tiles`` (DEM tiles and their mosaic),
  ``ingest`` (the ordered, acknowledged ingest of puts);
* state: ``store`` (SQLite), ``registry`` (the in-memory view rebuilt from it), ``incident`` (an incident's
  inputs and their assembly into the planner's inputs; shared local frames are ``gcs.geo.frames``);
* work: ``jobs`` (plan queues and worker threads), ``planwork`` (one plan: assemble, plan with the injected
  ``Planner``, persist), ``uplink`` (mission conversion over ``gcs.mission.site.build_site``, and the daemon's
  one long-lived MAVSDK fleet: a ``gcs.uplink.thread.FleetThread`` opened at startup with every known vehicle,
  told of each registration, closed at shutdown; vehicles discovered once, links followed by heartbeat),
  ``fleetops`` (stored plans -> missions -> uploads on that fleet, results stored, stage timings logged),
  ``status`` (the status document, with each vehicle's heartbeat link);
* Zenoh: ``zsession`` (session configuration), ``bridge`` (callbacks -> asyncio, replies, finalisation);
* lifecycle: ``daemon`` (startup, routing, handlers, shutdown; ``Daemon.subscribe`` tells displays such as the live
  map, ``gcs.web``, of each change), ``embedded`` (a daemon in a thread, with companions on its loop);
* clients: ``client`` (what ``sar-gcs put`` and ``sar-gcs request`` use), ``scenario_inputs`` (a configured
  scenario as the inputs a command post would put).
"""
