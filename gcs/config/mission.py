"""The ``[mission]`` section: turning planned paths into MAVLink missions (``docs/missions.md``)."""

from __future__ import annotations

from dataclasses import dataclass

from gcs.config.reader import TableReader, non_negative, positive
from gcs.errors import ConfigError

ALT_FRAMES = ("amsl", "rel_home", "terrain")
END_ACTIONS = ("rtl", "land")
# The waypoint search keeps this much margin inside every limit, so that rounding the items (degE7, cm
# heights) can never push a leg past a limit in the final check, which uses the exact limits.
ROUNDING_MARGIN_M = 0.05


@dataclass(frozen=True, slots=True)
class MissionParams:
    """The ``[mission]`` configuration (see ``config/default.toml`` for each key's meaning and unit)."""

    lateral_tolerance_m: float
    vertical_tolerance_m: float
    min_clearance_m: float
    max_alt_agl_m: float
    alt_frame: str
    vehicle_vertical_datum: str
    geoid_grid_dir: str
    takeoff_alt_agl_m: float
    end_action: str
    rtl_alt_rel_home_m: float
    camera_trigger_distance_m: float
    acceptance_radius_m: float
    fence: bool
    fence_margin_m: float
    rally_points_lat_lon_deg: tuple[tuple[float, float], ...]
    rally_alt_agl_m: float

    def __post_init__(self) -> None:
        for name in ("lateral_tolerance_m", "vertical_tolerance_m", "min_clearance_m", "max_alt_agl_m"):
            _require(getattr(self, name) > ROUNDING_MARGIN_M * 2, name, f"> {ROUNDING_MARGIN_M * 2} m")
        for name in ("takeoff_alt_agl_m", "camera_trigger_distance_m", "acceptance_radius_m", "fence_margin_m",
                     "rtl_alt_rel_home_m"):  # fmt: skip
            _require(getattr(self, name) >= 0, name, ">= 0 m")
        _require(self.rally_alt_agl_m > 0, "rally_alt_agl_m", "> 0 m")
        if self.min_clearance_m >= self.max_alt_agl_m:
            raise ConfigError("mission.min_clearance_m", f"must be below uav.alt_max_agl_m ({self.max_alt_agl_m} m)")
        if 0 < self.takeoff_alt_agl_m < self.min_clearance_m:
            raise ConfigError(
                "mission.takeoff_alt_agl_m",
                f"must be 0 (the path's start height) or >= min_clearance_m {self.min_clearance_m} m",
            )
        for name, value, choices in (("alt_frame", self.alt_frame, ALT_FRAMES),
                                     ("end_action", self.end_action, END_ACTIONS)):  # fmt: skip
            if value not in choices:
                raise ConfigError(f"mission.{name}", f"must be one of {list(choices)}, got {value!r}")
        for i, (lat, lon) in enumerate(self.rally_points_lat_lon_deg):
            if not (abs(lat) < 90 and abs(lon) <= 180):
                raise ConfigError(f"mission.rally_points_lat_lon_deg[{i}]", f"[{lat}, {lon}] deg is out of range")


def _require(ok: bool, name: str, what: str) -> None:
    if not ok:
        raise ConfigError(f"mission.{name}", f"must be {what}")


def parse_mission(m: TableReader, alt_max_agl_m: float) -> MissionParams:
    """``[mission]``: path -> mission conversion; the height ceiling is ``uav.alt_max_agl_m``."""
    rally = m.raw("rally_points_lat_lon_deg")
    ok = isinstance(rally, list) and all(
        isinstance(p, list) and len(p) == 2 and all(isinstance(c, int | float) and not isinstance(c, bool) for c in p)
        for p in rally
    )
    if not ok:
        raise ConfigError(
            m.key("rally_points_lat_lon_deg"), f"must be a list of [lat, lon] pairs in deg, got {rally!r}"
        )
    return MissionParams(
        lateral_tolerance_m=m.number("lateral_tolerance_m", "m", positive, "> 0"),
        vertical_tolerance_m=m.number("vertical_tolerance_m", "m", positive, "> 0"),
        min_clearance_m=m.number("min_clearance_m", "m", positive, "> 0"),
        max_alt_agl_m=alt_max_agl_m,
        alt_frame=m.text("alt_frame", ("amsl", "rel_home", "terrain")),
        vehicle_vertical_datum=m.text("vehicle_vertical_datum", ("as_dem", "EGM96", "EGM2008")),
        geoid_grid_dir=m.text("geoid_grid_dir"),
        takeoff_alt_agl_m=m.number("takeoff_alt_agl_m", "m", non_negative, ">= 0"),
        end_action=m.text("end_action", ("rtl", "land")),
        rtl_alt_rel_home_m=m.number("rtl_alt_rel_home_m", "m", non_negative, ">= 0"),
        camera_trigger_distance_m=m.number("camera_trigger_distance_m", "m", non_negative, ">= 0"),
        acceptance_radius_m=m.number("acceptance_radius_m", "m", non_negative, ">= 0"),
        fence=m.flag("fence"),
        fence_margin_m=m.number("fence_margin_m", "m", non_negative, ">= 0"),
        rally_points_lat_lon_deg=tuple((float(p[0]), float(p[1])) for p in rally),
        rally_alt_agl_m=m.number("rally_alt_agl_m", "m", positive, "> 0"),
    )
