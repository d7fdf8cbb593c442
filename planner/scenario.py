"""Frozen, typed description of a search incident in the local metric frame.

All positions are local ENU metres (``x`` east, ``y`` north) relative to the frame origin, which is the
south-west corner of the search area at ``origin``'s latitude and longitude. Times are seconds since the
last known point (LKP) was established.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidScenarioError, require
from planner.flight import VehicleLimits, Wind
from planner.geometry import is_simple_polygon, points_in_polygon
from planner.grid import GridSpec
from planner.terrain import Terrain

FloatArray = NDArray[np.float64]


def as_point(value: object, field_name: str) -> FloatArray:
    """Coerce ``value`` to a finite ``(2,)`` float array or raise naming ``field_name``."""
    arr = np.asarray(value, dtype=np.float64)
    require(arr.shape == (2,), field_name, f"must be an [x, y] pair in metres, got shape {arr.shape}")
    require(bool(np.all(np.isfinite(arr))), field_name, f"must be finite metres, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, slots=True)
class GeoOrigin:
    """WGS84 position of the local frame origin (the search area's south-west corner)."""

    lat_deg: float
    lon_deg: float

    def __post_init__(self) -> None:
        require(-90.0 < self.lat_deg < 90.0, "origin_lat_deg", f"must be in (-90, 90) deg, got {self.lat_deg}")
        require(-180.0 <= self.lon_deg <= 180.0, "origin_lon_deg", f"must be in [-180, 180] deg, got {self.lon_deg}")


@dataclass(frozen=True, slots=True)
class Sector:
    """A ground-search sector assigned to a team of human searchers.

    polygon_enu_m: ``(n, 2)`` simple polygon, metres, without the closing vertex.
    entry_enu_m, exit_enu_m: ``(2,)`` points inside the polygon where the team enters and leaves.
    lanes_per_searcher: lawnmower lanes each searcher walks (odd counts end on the far side, near the exit).
    """

    sector_id: str
    polygon_enu_m: FloatArray
    entry_enu_m: FloatArray
    exit_enu_m: FloatArray
    searcher_count: int
    searcher_speed_m_s: float
    lanes_per_searcher: int = 3

    def __post_init__(self) -> None:
        poly = np.asarray(self.polygon_enu_m, dtype=np.float64)
        require(poly.ndim == 2 and poly.shape[1] == 2, "polygon_enu_m", f"must be (n, 2) metres, got {poly.shape}")
        if len(poly) >= 2 and np.allclose(poly[0], poly[-1]):
            poly = poly[:-1]
        require(len(poly) >= 3, "polygon_enu_m", f"needs at least 3 distinct vertices, got {len(poly)}")
        require(bool(np.all(np.isfinite(poly))), "polygon_enu_m", "vertices must be finite metres")
        require(is_simple_polygon(poly), "polygon_enu_m", f"sector {self.sector_id!r} polygon is self-intersecting")
        poly.setflags(write=False)
        object.__setattr__(self, "polygon_enu_m", poly)
        for name in ("entry_enu_m", "exit_enu_m"):
            point = as_point(getattr(self, name), name)
            object.__setattr__(self, name, point)
            require(
                bool(points_in_polygon(point[None, :], poly, boundary_tol_m=1.0)[0]),
                name,
                f"{point.tolist()} m lies outside sector {self.sector_id!r}",
            )
        require(self.searcher_count >= 0, "searcher_count", f"must be >= 0, got {self.searcher_count}")
        require(
            np.isfinite(self.searcher_speed_m_s) and self.searcher_speed_m_s > 0,
            "searcher_speed_m_s",
            f"must be > 0 m/s, got {self.searcher_speed_m_s} m/s",
        )
        require(self.lanes_per_searcher >= 1, "lanes_per_searcher", f"must be >= 1, got {self.lanes_per_searcher}")


@dataclass(frozen=True, slots=True)
class NoFlyZone:
    """An infinitely tall cylinder UAVs must never enter: centre ``(2,)`` metres, radius metres."""

    zone_id: str
    centre_enu_m: FloatArray
    radius_m: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre_enu_m", as_point(self.centre_enu_m, "centre_enu_m"))
        require(
            np.isfinite(self.radius_m) and self.radius_m > 0,
            "radius_m",
            f"no-fly zone {self.zone_id!r} radius must be > 0 m, got {self.radius_m} m",
        )


@dataclass(frozen=True, slots=True)
class UavSpec:
    """One aircraft of the team and its sortie: it launches at ``start_enu_m`` and is recovered at
    ``end_enu_m`` (its launch and recovery points), cruises at ``speed_m_s`` (airspeed), may fly paths of at
    most ``path_length_budget_m`` and stay in the air at most ``endurance_s * (1 - reserve_fraction)``
    (``endurance_s`` inf: no air-time limit beyond the length budget); ``limits`` is what its airframe can do.
    ``launch_delay_s`` is when it launches after the search start (the team's launches are staggered)."""

    uav_id: str
    start_enu_m: FloatArray
    end_enu_m: FloatArray
    speed_m_s: float
    path_length_budget_m: float
    endurance_s: float = float("inf")
    reserve_fraction: float = 0.2
    limits: VehicleLimits = field(default_factory=VehicleLimits)
    launch_delay_s: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "start_enu_m", as_point(self.start_enu_m, "start_enu_m"))
        object.__setattr__(self, "end_enu_m", as_point(self.end_enu_m, "end_enu_m"))
        require(
            np.isfinite(self.speed_m_s) and self.speed_m_s > 0,
            "speed_m_s",
            f"UAV {self.uav_id!r} speed must be > 0 m/s, got {self.speed_m_s} m/s",
        )
        budget = self.path_length_budget_m
        require(
            budget > 0 and (np.isfinite(budget) or np.isfinite(self.endurance_s)),
            "path_length_budget_m",
            f"UAV {self.uav_id!r} budget must be > 0 m (finite unless endurance_s is), got {budget} m",
        )
        require(
            not np.isnan(self.endurance_s) and self.endurance_s > 0,
            "endurance_s",
            f"UAV {self.uav_id!r} endurance must be > 0 s, got {self.endurance_s} s",
        )
        require(
            0 <= self.reserve_fraction < 1,
            "reserve_fraction",
            f"UAV {self.uav_id!r} reserve must be in [0, 1), got {self.reserve_fraction}",
        )
        require(
            np.isfinite(self.launch_delay_s) and self.launch_delay_s >= 0,
            "launch_delay_s",
            f"UAV {self.uav_id!r} launch delay must be >= 0 s, got {self.launch_delay_s} s",
        )

    @property
    def air_time_budget_s(self) -> float:
        """The longest sortie it may fly: endurance less the reserve."""
        return self.endurance_s * (1.0 - self.reserve_fraction)

    @property
    def reserve_s(self) -> float:
        return self.endurance_s * self.reserve_fraction


@dataclass(frozen=True, slots=True)
class UavTeam:
    """The UAV team and the limits shared by all its aircraft."""

    uavs: tuple[UavSpec, ...]
    alt_min_agl_m: float = 15.0
    alt_max_agl_m: float = 120.0
    camera_fov_deg: float = 60.0
    launch_interval_s: float = 30.0

    def __post_init__(self) -> None:
        require(
            np.isfinite(self.launch_interval_s) and self.launch_interval_s > 0,
            "uav.launch_interval_s",
            f"must be > 0 s, got {self.launch_interval_s} s",
        )
        ids = [u.uav_id for u in self.uavs]
        require(len(ids) == len(set(ids)), "uav.vehicles", f"uav_id values must be unique, got {ids}")
        require(
            0 < self.alt_min_agl_m < self.alt_max_agl_m,
            "uav.alt_min_agl_m",
            f"need 0 < alt_min_agl_m < alt_max_agl_m, got {self.alt_min_agl_m} m and {self.alt_max_agl_m} m",
        )
        require(
            0 < self.camera_fov_deg < 170,
            "uav.camera_fov_deg",
            f"must be in (0, 170) deg, got {self.camera_fov_deg} deg",
        )

    @property
    def count(self) -> int:
        return len(self.uavs)


@dataclass(frozen=True, slots=True)
class SearchTiming:
    """When the search runs, in seconds since the LKP."""

    search_start_s: float = 0.0
    search_duration_s: float = 3600.0

    def __post_init__(self) -> None:
        require(self.search_start_s >= 0, "scenario.search_start_s", f"must be >= 0 s, got {self.search_start_s} s")
        require(
            self.search_duration_s > 0,
            "scenario.search_duration_s",
            f"must be > 0 s, got {self.search_duration_s} s",
        )

    @property
    def search_end_s(self) -> float:
        return self.search_start_s + self.search_duration_s


@dataclass(frozen=True, slots=True)
class Scenario:
    """A whole incident: area, terrain, LKP, sectors, no-fly zones, UAV team and timing."""

    name: str
    origin: GeoOrigin
    terrain: Terrain
    lkp_enu_m: FloatArray
    sectors: tuple[Sector, ...] = ()
    no_fly_zones: tuple[NoFlyZone, ...] = ()
    uav_team: UavTeam = field(default_factory=lambda: UavTeam(()))
    timing: SearchTiming = field(default_factory=SearchTiming)
    wind: Wind = field(default_factory=Wind)

    def __post_init__(self) -> None:
        lkp = as_point(self.lkp_enu_m, "lost_person.lkp_enu_m")
        object.__setattr__(self, "lkp_enu_m", lkp)
        require(
            bool(self.grid.contains(lkp[None, :])[0]),
            "lost_person.lkp_enu_m",
            f"{lkp.tolist()} m lies outside the search area {self.grid.extent_m} m (x_min, x_max, y_min, y_max)",
        )
        ids = [s.sector_id for s in self.sectors]
        require(len(ids) == len(set(ids)), "sectors", f"sector_id values must be unique, got {ids}")
        for i, sector in enumerate(self.sectors):
            for name in ("entry_enu_m", "exit_enu_m"):
                point = getattr(sector, name)
                if not self.grid.contains(point[None, :])[0]:
                    raise InvalidScenarioError(f"sectors[{i}].{name}", f"{point.tolist()} m is outside the area")
        for i, uav in enumerate(self.uav_team.uavs):
            for name in ("start_enu_m", "end_enu_m"):
                point = getattr(uav, name)
                if not self.grid.contains(point[None, :])[0]:
                    raise InvalidScenarioError(f"uav.vehicles[{i}].{name}", f"{point.tolist()} m is outside the area")

    @property
    def grid(self) -> GridSpec:
        return self.terrain.grid
