"""The live map at the command post: ``sar-gcs serve`` with ``[http] listen`` serves a page beside the daemon.

The page and its API are documented in ``docs/web.md``. Split by concept:

* ``sources``: what the page shows that the daemon knows (the belief grid and its bounds, vehicle states, the
  terrain): small read-only accessors over :class:`gcs.service.daemon.Daemon`, to swap as the daemon grows;
* ``layers``: the incident as GeoJSON layers (sectors, no-fly zones, LKP, planned paths, tracks, vehicles);
* ``raster``: the hillshade and belief PNG overlays (rendered in a thread, cached by revision);
* ``pos_curve``: the latest plan's probability of success over time, on the belief it was planned on;
* ``auth``: HTTP Basic against the Zenoh identities (credentials file, operator role from the ACL);
* ``events``: the server-sent event stream of the daemon's changes;
* ``app``: the Starlette application (routes, errors, static files); ``server``: uvicorn on the daemon's loop.
"""
