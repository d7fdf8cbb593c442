"""The command-post KML: missions with heights, planned paths, no-fly zones, sectors and the LKP."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import numpy as np

from gcs.geo.geodetic import e7_to_deg
from gcs.mission.convert import convert_path
from gcs.mission.items import MavCmd
from gcs.mission.kml import KML_NS, plan_kml
from gcs.outputs.plan_geojson import plan_geojson, read_plan
from planner.scenario import NoFlyZone
from tests.gcs import mission_helpers as mh

NS = {"k": KML_NS}


def _coords(el: ET.Element) -> np.ndarray:
    text = el.find(".//k:coordinates", NS).text
    return np.array([[float(v) for v in c.split(",")] for c in text.split()])


def test_kml_holds_missions_paths_zones_sectors_and_lkp():
    terrain = mh.terrain(9)
    zones = (NoFlyZone("mast", np.array([200.0, 1000.0]), 45.0),)
    scen = mh.scenario(terrain, zones)
    rng = np.random.default_rng(9)
    paths = [mh.curvy_path(rng, 1200.0, uav_id=u, n=15) for u in ("uav1", "uav2")]
    doc = read_plan(json.loads(json.dumps(plan_geojson(scen, paths, [], {}))))
    site = mh.site(terrain, zones)
    missions = [convert_path(p.uav_id, p.sample(1.0), site, mh.mission_params(rtl_alt_rel_home_m=150.0), ap, 8.0)
                for p, ap in zip(paths, ("px4", "ardupilot"), strict=True)]  # fmt: skip
    root = ET.fromstring(plan_kml(doc, missions, site))
    folders = {f.find("k:name", NS).text: f for f in root.iter(f"{{{KML_NS}}}Folder")}
    assert set(folders) == {"UAV missions", "Planned paths", "No-fly zones", "Sectors", "LKP"}

    marks = {p.find("k:name", NS).text: p for p in folders["UAV missions"].iter(f"{{{KML_NS}}}Placemark")}
    assert set(marks) == {"uav1 mission", "uav1 home", "uav2 mission", "uav2 home"}
    for m in missions:
        line = marks[f"{m.uav_id} mission"]
        assert line.find(".//k:altitudeMode", NS).text == "absolute"
        coords = _coords(line)
        flown = (MavCmd.NAV_TAKEOFF, MavCmd.NAV_WAYPOINT, MavCmd.NAV_LAND)
        nav = [it for it in m.vehicle_mission.mission if it.command in flown]
        nav = [it for it in nav if not (m.autopilot == "ardupilot" and it.seq == 0)]
        assert len(coords) == len(nav) and nav[-1].command == MavCmd.NAV_LAND  # takeoff ... landing point
        assert np.allclose(coords[:, 0], e7_to_deg([it.y for it in nav]), atol=1e-8)
        assert np.allclose(coords[:, 1], e7_to_deg([it.x for it in nav]), atol=1e-8)
        heights = [it.z for it in nav[:-1]] + [nav[-2].z]  # LAND is reached at the last waypoint's height
        assert np.allclose(coords[:, 2], heights, atol=0.011)  # GLOBAL_INT: vehicle AMSL

    planned = list(folders["Planned paths"].iter(f"{{{KML_NS}}}Placemark"))
    assert len(planned) == 2 and np.allclose(_coords(planned[0])[:, 2], doc.uav_paths[0].alt_amsl_m, atol=0.01)
    ring = _coords(next(folders["No-fly zones"].iter(f"{{{KML_NS}}}Placemark")))
    r = np.linalg.norm(site.frame.to_enu_m(ring[:, 0], ring[:, 1]) - zones[0].centre_enu_m, axis=1)
    assert np.allclose(r, 45.0, atol=0.01) and np.allclose(ring[0], ring[-1])
    sector = next(folders["Sectors"].iter(f"{{{KML_NS}}}Placemark"))
    assert sector.find("k:name", NS).text == "A" and len(_coords(sector)) == 5
    lkp = _coords(next(folders["LKP"].iter(f"{{{KML_NS}}}Placemark")))[0]
    assert np.allclose(site.frame.to_enu_m(lkp[0], lkp[1])[0], scen.lkp_enu_m, atol=0.01)
