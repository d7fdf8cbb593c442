"""The command-post daemon (``sar-gcs serve``) and its Zenoh clients.

Split by concept: ``protocol`` (key expressions, codes, wire JSON), ``store`` (SQLite), ``intake``
(validation of every input), ``tiles`` and ``mosaic`` (DEM tiles), ``incident`` (incident state and its
assembly into a planner ``Scenario``), ``jobs`` (plan queue and worker threads), ``uplink`` (mission
conversion and fleet upload), ``zsession`` (Zenoh configuration), ``bridge`` (Zenoh <-> asyncio),
``daemon`` (the service lifecycle) and ``client`` (what ``sar-gcs request`` / ``put`` use).
"""
