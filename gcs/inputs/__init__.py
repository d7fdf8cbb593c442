"""Readers of files other tools write: CalTopo/SARTopo exports (``caltopo``) and GPX tracks (``gpx``)."""
