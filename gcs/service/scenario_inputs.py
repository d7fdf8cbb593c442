"""A configured scenario (e.g. the embedded ``paper.toml``) as the inputs a command post would put.

Used by the demo, the service benchmark and the tests: the terrain as one GeoTIFF tile (in the scenario's
local transverse Mercator CRS, so the tile's extent is exactly the scenario's area), each sector as a
CalTopo-style assignment Feature, the no-fly zones as Point Features with ``radius_m``, the LKP, and a fleet
registration per vehicle with the scenario's start/end points as launch/recovery points and its airframe limits
(the scenario's, for a vehicle it names). The wind is not put: the daemon plans with ``[scenario] wind_*``
until one is.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
from rasterio.io import MemoryFile
from rasterio.transform import from_origin

from gcs.config.fleet import VehicleConfig
from gcs.config.scenario import ScenarioConfig
from gcs.geo.geodetic import LocalFrame
from gcs.service.client import PutItem
from gcs.service.intake import limits_json
from gcs.service.times import format_utc
from planner.terrain import Terrain


def terrain_geotiff(terrain: Terrain, frame: LocalFrame, nodata: float | None = None) -> bytes:
    """``terrain`` as float32 GeoTIFF bytes in ``frame``'s CRS (north-up rows, pixel = grid cell)."""
    g = terrain.grid
    x0, _, _, y_max = g.extent_m
    profile: dict[str, Any] = {
        "driver": "GTiff",
        "width": g.n_x,
        "height": g.n_y,
        "count": 1,
        "dtype": "float32",
        "crs": frame.crs.to_wkt(),
        "transform": from_origin(x0, y_max, g.resolution_m, g.resolution_m),
    }
    if nodata is not None:
        profile["nodata"] = nodata
    with MemoryFile() as mem:
        with mem.open(**profile) as ds:
            ds.write(terrain.elevation_amsl_m[::-1].astype(np.float32), 1)
        return bytes(mem.read())


def _lonlat(frame: LocalFrame, xy: Any) -> list[float]:
    lon, lat = frame.to_wgs84_deg(np.asarray(xy, dtype=np.float64)[None, :])[0]
    return [round(float(lon), 9), round(float(lat), 9)]


def sector_feature(cfg: ScenarioConfig, index: int) -> dict[str, Any]:
    frame = LocalFrame(cfg.origin)
    s = cfg.sectors[index]
    ring = [_lonlat(frame, v) for v in s.polygon_enu_m]
    ring.append(ring[0])
    return {
        "type": "Feature",
        "id": s.sector_id,
        "geometry": {"type": "Polygon", "coordinates": [ring]},
        "properties": {
            "class": "Assignment",
            "title": f"Sector {s.sector_id}",
            "status": "PREPARED",
            "resourceType": "GROUND",
            "entry": _lonlat(frame, s.entry_enu_m),
            "exit": _lonlat(frame, s.exit_enu_m),
            "searcher_count": s.searcher_count,
            "searcher_speed_m_s": s.searcher_speed_m_s,
            "lanes_per_searcher": s.lanes_per_searcher,
        },
    }


def with_lkp_time(items: list[PutItem], lkp_us: int, search_start_us: int | None = None) -> list[PutItem]:
    """``items`` with the LKP seen at ``lkp_us`` (its ``time_utc``, microseconds since the epoch) and, with
    ``search_start_us``, the search started then (``search_start_utc`` instead of ``search_start_s``)."""
    out = []
    for item in items:
        if item.kind == "lkp":
            doc = json.loads(item.payload)
            doc["properties"]["time_utc"] = format_utc(lkp_us)
            if search_start_us is not None:
                del doc["properties"]["search_start_s"]
                doc["properties"]["search_start_utc"] = format_utc(search_start_us)
            item = PutItem("lkp", item.item_id, _dumps(doc))
        out.append(item)
    return out


def scenario_inputs(
    cfg: ScenarioConfig, fleet: tuple[VehicleConfig, ...], terrain: Terrain, tile_id: str = "terrain"
) -> list[PutItem]:
    """Every input of ``cfg`` for the daemon, DEM tile first (so sectors are checked against it)."""
    frame = LocalFrame(cfg.origin)
    items = [PutItem("dem", tile_id, terrain_geotiff(terrain, frame))]
    for i, s in enumerate(cfg.sectors):
        items.append(PutItem("sectors", s.sector_id, _dumps(sector_feature(cfg, i))))
    for z in cfg.no_fly_zones:
        feature = {
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": _lonlat(frame, z.centre_enu_m)},
            "properties": {"radius_m": z.radius_m},
        }
        items.append(PutItem("nofly", z.zone_id, _dumps(feature)))
    lkp = {
        "type": "Feature",
        "geometry": {"type": "Point", "coordinates": _lonlat(frame, cfg.lost_person.lkp_enu_m)},
        "properties": {"search_start_s": cfg.timing.search_start_s},
    }
    items.append(PutItem("lkp", "lkp", _dumps(lkp)))
    starts = {u.uav_id: u for u in cfg.uav_team.uavs}
    for v in fleet:
        reg: dict[str, Any] = {
            "connection_url": v.connection_url,
            "system_id": v.system_id,
            "autopilot": v.autopilot,
            "speed_m_s": v.speed_m_s,
            "endurance_s": v.endurance_s,
            **limits_json(v.limits),
        }
        if v.uav_id in starts:
            reg["launch"] = _lonlat(frame, starts[v.uav_id].start_enu_m)
            reg["recovery"] = _lonlat(frame, starts[v.uav_id].end_enu_m)
            reg.update(limits_json(starts[v.uav_id].limits))
        items.append(PutItem("fleet", v.uav_id, _dumps(reg)))
    return items


def _dumps(doc: dict[str, Any]) -> bytes:
    return json.dumps(doc).encode()
