"""An incident's inputs (:class:`IncidentState`) and their assembly into the planner's inputs (the
``Scenario`` and the world's parameters, :class:`~gcs.planning.types.PlanningInputs`).

Planning area (see ``docs/api.md``): the bounding box of every active sector, the LKP, the no-fly zones and the
vehicles' launch/recovery points, grown by ``service.area.margin_m`` on every side, then clipped to the extent of
the DEM tiles that overlap it. Its south-west corner becomes the incident's frame origin, and the grid has
``area.resolution_m`` cells. A sector, LKP or launch point beyond the DEM tiles is an ``outside_terrain`` error.

Vehicles start at their registered launch point (or, without one, at the entry of the sectors taken in turn)
and end at their recovery point (else the launch point, else that sector's exit). Each flies a sortie (takeoff,
path, landing) within ``endurance_s * (1 - [uav] reserve_fraction)`` in the incident's wind (its
``sar/<incident>/wind``, else ``[scenario] wind_*``), with its airframe limits; the path length it may plan
follows from that (:func:`planner.sortie.with_sortie_budgets`). A vehicle whose air time cannot take it from
launch to recovery is an ``invalid_value`` naming ``fleet.<uav_id>.endurance_s`` (``wind.speed_m_s`` when the
wind is as fast as it flies). The lost-person model is the configured one, or the ring model with the
statistics of the LKP's subject category when ``service.subject_categories`` has it.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from gcs.config.fleet import VehicleConfig
from gcs.config.scenario import ScenarioConfig
from gcs.config.service import AreaConfig, ServiceConfig
from gcs.errors import ConfigError
from gcs.geo.frames import frame_at, frame_near
from gcs.geo.geodetic import LocalFrame
from gcs.planning.types import PlanningInputs
from gcs.planning.world import planning_inputs
from gcs.service.intake import FleetInput, LkpInput, LonLat, NoFlyInput, SectorInput, WindInput, sector_in_frame
from gcs.service.protocol import SINGLE_KINDS, Code, ServiceError
from gcs.service.tiles import Mosaic, TileInput, mosaic_tiles
from gcs.service.tracks import ClueInput, TrackInput
from planner.errors import InfeasibleRequestError
from planner.flight import Wind
from planner.grid import GridSpec
from planner.lost_person import RingDistanceParams
from planner.scenario import GeoOrigin, NoFlyZone, UavSpec, UavTeam
from planner.sortie import sortie_length_budget_m

logger = logging.getLogger(__name__)

Record = SectorInput | TileInput | NoFlyInput | LkpInput | WindInput | FleetInput | TrackInput | ClueInput


@dataclass(frozen=True, slots=True)
class IncidentState:
    """A snapshot of one incident's accepted inputs. Never mutated: changes build a new snapshot, so worker
    threads can read one while the event loop moves on. ``tiles_revision`` changes whenever a tile does."""

    incident: str
    revision: int = 0
    tiles_revision: int = 0
    sectors: Mapping[str, SectorInput] = field(default_factory=dict)
    tiles: Mapping[str, TileInput] = field(default_factory=dict)
    nofly: Mapping[str, NoFlyInput] = field(default_factory=dict)
    fleet: Mapping[str, FleetInput] = field(default_factory=dict)
    tracks: Mapping[str, TrackInput] = field(default_factory=dict)
    clues: Mapping[str, ClueInput] = field(default_factory=dict)
    lkp: LkpInput | None = None
    wind: WindInput | None = None
    updated_utc: Mapping[str, str] = field(default_factory=dict)

    def count(self, kind: str) -> int:
        return len(self._items(kind)) if kind not in SINGLE_KINDS else int(self._single(kind) is not None)

    def _items(self, kind: str) -> Mapping[str, Any]:
        return {
            "sectors": self.sectors, "dem": self.tiles, "nofly": self.nofly, "fleet": self.fleet,
            "tracks": self.tracks, "clues": self.clues,
        }[kind]  # fmt: skip

    def _single(self, kind: str) -> LkpInput | WindInput | None:
        return self.lkp if kind == "lkp" else self.wind

    def has(self, kind: str, item_id: str) -> bool:
        return self._single(kind) is not None if kind in SINGLE_KINDS else item_id in self._items(kind)

    def with_input(self, kind: str, item_id: str, record: Record, revision: int, when: str) -> IncidentState:
        updated = {**self.updated_utc, f"{kind}/{item_id}": when}
        if kind == "lkp":
            assert isinstance(record, LkpInput)
            return replace(self, revision=revision, lkp=record, updated_utc=updated)
        if kind == "wind":
            assert isinstance(record, WindInput)
            return replace(self, revision=revision, wind=record, updated_utc=updated)
        items = {**self._items(kind), item_id: record}
        return self._replace_items(kind, items, revision, updated)

    def without(self, kind: str, item_id: str, revision: int) -> IncidentState:
        updated = {k: v for k, v in self.updated_utc.items() if k != f"{kind}/{item_id}"}
        if kind == "lkp":
            return replace(self, revision=revision, lkp=None, updated_utc=updated)
        if kind == "wind":
            return replace(self, revision=revision, wind=None, updated_utc=updated)
        items = {k: v for k, v in self._items(kind).items() if k != item_id}
        return self._replace_items(kind, items, revision, updated)

    def _replace_items(self, kind: str, items: dict[str, Any], revision: int, updated: dict[str, str]) -> IncidentState:
        tiles_revision = revision if kind == "dem" else self.tiles_revision
        state = replace(self, revision=revision, tiles_revision=tiles_revision, updated_utc=updated)
        if kind == "sectors":
            return replace(state, sectors=items)
        if kind == "dem":
            return replace(state, tiles=items)
        if kind == "nofly":
            return replace(state, nofly=items)
        if kind == "tracks":
            return replace(state, tracks=items)
        if kind == "clues":
            return replace(state, clues=items)
        return replace(state, fleet=items)

    def vehicles(self, configured: tuple[VehicleConfig, ...] = ()) -> dict[str, FleetInput]:
        """Registered vehicles over the daemon's configured ``[[fleet]]`` (a registration wins)."""
        out = {v.uav_id: FleetInput(v, None, None) for v in configured}
        out.update(self.fleet)
        return dict(sorted(out.items()))

    def active_sectors(self) -> list[SectorInput]:
        return [s for _, s in sorted(self.sectors.items()) if s.active]


@dataclass(frozen=True, slots=True)
class Assembly:
    """What the planner gets for an incident (``inputs``), and what ``status`` reports about it."""

    inputs: PlanningInputs
    frame: LocalFrame
    mosaic: Mosaic
    uav_ids: tuple[str, ...]
    lost_person_model: str


def missing_inputs(state: IncidentState, vehicles: Mapping[str, FleetInput]) -> list[str]:
    """Names of the inputs planning still needs."""
    missing = []
    if state.lkp is None:
        missing.append("lkp")
    if not state.tiles:
        missing.append("dem")
    if not vehicles:
        missing.append("fleet")
    return missing


class MosaicCache:
    """The last mosaic per incident, keyed by the incident's tiles revision and grid (thread-safe)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._entries: dict[str, tuple[tuple[int, GridSpec, GeoOrigin], Mosaic]] = {}

    def get(self, incident: str, key: tuple[int, GridSpec, GeoOrigin]) -> Mosaic | None:
        with self._lock:
            entry = self._entries.get(incident)
        return entry[1] if entry is not None and entry[0] == key else None

    def put(self, incident: str, key: tuple[int, GridSpec, GeoOrigin], mosaic: Mosaic) -> None:
        with self._lock:
            self._entries[incident] = (key, mosaic)


@dataclass(frozen=True, slots=True)
class Assembler:
    """Builds :class:`Assembly` objects from snapshots; safe to call from worker threads."""

    base: ScenarioConfig
    service: ServiceConfig
    configured_fleet: tuple[VehicleConfig, ...]
    read_tile: Callable[[str, str], bytes | None]
    cache: MosaicCache = field(default_factory=MosaicCache)
    battery: Callable[[str, str], float | None] | None = None  # (incident, uav_id) -> battery_fraction, or None

    def assemble(self, state: IncidentState, uav_ids: tuple[str, ...] | None = None) -> Assembly:
        vehicles = state.vehicles(self.configured_fleet)
        missing = missing_inputs(state, vehicles)
        if missing:
            raise ServiceError(Code.NOT_READY, f"incident {state.incident!r} has no {', '.join(missing)} yet")
        chosen = _choose_vehicles(vehicles, uav_ids)
        assert state.lkp is not None
        origin, grid = plan_area(state, chosen, self.service.area, self.base.grid.resolution_m)
        if grid.n_cells > self.service.limits.max_grid_cells:
            raise ServiceError(
                Code.LIMIT_EXCEEDED,
                f"the planning area needs {grid.n_x} x {grid.n_y} cells, more than service.limits.max_grid_cells "
                f"= {self.service.limits.max_grid_cells}",
            )
        frame = frame_at(origin)
        mosaic = self._mosaic(state, grid, origin, frame)
        cfg, model = self._scenario_config(state, chosen, origin, grid, frame, mosaic)
        check_sorties(cfg.uav_team, cfg.wind)
        try:
            inputs = planning_inputs(cfg, terrain=mosaic.terrain)
        except ConfigError as err:
            raise ServiceError(Code.INVALID_GEOMETRY, str(err), err.key) from None
        return Assembly(inputs, frame, mosaic, tuple(chosen), model)

    def _mosaic(self, state: IncidentState, grid: GridSpec, origin: GeoOrigin, frame: LocalFrame) -> Mosaic:
        key = (state.tiles_revision, grid, origin)
        cached = self.cache.get(state.incident, key)
        if cached is not None:
            return cached
        bounds = _grid_bounds_lonlat(frame, grid)
        tiles = [t for t in state.tiles.values() if t.overlaps(bounds)]
        mosaic = mosaic_tiles(
            tiles,
            lambda tile_id: self.read_tile(state.incident, tile_id),
            grid,
            frame,
            self.service.area.max_fill_fraction,
        )
        self.cache.put(state.incident, key, mosaic)
        return mosaic

    def _scenario_config(
        self,
        state: IncidentState,
        vehicles: dict[str, FleetInput],
        origin: GeoOrigin,
        grid: GridSpec,
        frame: LocalFrame,
        mosaic: Mosaic,
    ) -> tuple[ScenarioConfig, str]:
        assert state.lkp is not None
        base = self.base
        sectors = tuple(sector_in_frame(s, frame) for s in state.active_sectors())
        no_fly = tuple(
            NoFlyZone(z.zone_id, _xy(frame, z.centre_lonlat), z.radius_m) for _, z in sorted(state.nofly.items())
        )
        uavs = _uav_specs(vehicles, sectors, frame, base.uav_defaults.reserve_fraction, self._battery(state.incident))
        lost_person, model = self._lost_person(state.lkp, frame)
        timing = base.timing
        if state.lkp.search_start_s is not None:
            timing = replace(timing, search_start_s=state.lkp.search_start_s)
        cfg = replace(
            base,
            name=state.incident,
            origin=origin,
            grid=grid,
            timing=timing,
            terrain=replace(base.terrain, vertical_datum=mosaic.terrain.vertical_datum),
            lost_person=lost_person,
            sectors=sectors,
            no_fly_zones=no_fly,
            uav_team=replace(base.uav_team, uavs=uavs),
            wind=self.wind(state),
        )
        return cfg, model

    def _battery(self, incident: str) -> Callable[[str], float | None]:
        """Each vehicle's known battery fraction (``None``: full, after a battery swap)."""
        known = self.battery
        return (lambda _uav_id: None) if known is None else (lambda uav_id: known(incident, uav_id))

    def wind(self, state: IncidentState) -> Wind:
        """The incident's wind: the one put on ``sar/<incident>/wind``, else ``[scenario] wind_*``."""
        if state.wind is None:
            return self.base.wind
        return Wind(state.wind.speed_m_s, state.wind.from_deg)

    def _lost_person(self, lkp: LkpInput, frame: LocalFrame) -> tuple[Any, str]:
        lp = replace(self.base.lost_person, lkp_enu_m=tuple(_xy(frame, lkp.lonlat).tolist()))
        for category in self.service.subject_categories:
            if category.category == lkp.subject_category:
                ring_base = lp.ring if lp.ring is not None else RingDistanceParams(category.distance_quantiles_km)
                ring = replace(
                    ring_base,
                    distance_quantiles_km=category.distance_quantiles_km,
                    mobile_time_scale_s=category.mobile_time_scale_s,
                    mobile_time_shape=category.mobile_time_shape,
                )
                return replace(lp, model="ring", ring=ring), f"ring ({category.category})"
        return lp, lp.model


def _xy(frame: LocalFrame, point: LonLat) -> np.ndarray:
    return np.asarray(frame.to_enu_m(point[0], point[1])[0])


def _choose_vehicles(vehicles: dict[str, FleetInput], uav_ids: tuple[str, ...] | None) -> dict[str, FleetInput]:
    if uav_ids is None:
        return vehicles
    unknown = [u for u in uav_ids if u not in vehicles]
    if unknown:
        raise ServiceError(
            Code.UNKNOWN_UAV, f"vehicles {unknown} are not registered (registered: {sorted(vehicles)})", "uav_ids"
        )
    return {u: vehicles[u] for u in uav_ids}


def _uav_specs(
    vehicles: dict[str, FleetInput],
    sectors: tuple[Any, ...],
    frame: LocalFrame,
    reserve: float,
    battery: Callable[[str], float | None] = lambda _uav_id: None,
) -> tuple[UavSpec, ...]:
    """Each vehicle's spec; a known ``battery`` fraction (0-1) scales its endurance (and the reserve with it)."""
    specs = []
    for i, (uav_id, v) in enumerate(sorted(vehicles.items())):
        sector = sectors[i % len(sectors)] if sectors else None
        if v.launch_lonlat is not None:
            start = _xy(frame, v.launch_lonlat)
        elif sector is not None:
            start = sector.entry_enu_m
        else:
            raise ServiceError(
                Code.NOT_READY, f"vehicle {uav_id!r} has no launch point and the incident has no active sector", "fleet"
            )
        if v.recovery_lonlat is not None:
            end = _xy(frame, v.recovery_lonlat)
        elif v.launch_lonlat is not None or sector is None:
            end = start
        else:
            end = sector.exit_enu_m
        c = v.vehicle
        fraction = battery(uav_id)
        endurance_s = c.endurance_s if fraction is None else c.endurance_s * min(max(fraction, 0.0), 1.0)
        spec = UavSpec(uav_id, start, end, c.speed_m_s, float("inf"), endurance_s, reserve, c.limits)
        specs.append(spec)  # its length budget comes from its air time (planner.sortie.with_sortie_budgets)
    return tuple(specs)


def check_sorties(team: UavTeam, wind: Wind) -> None:
    """Every vehicle's air time must take it from launch to recovery in ``wind`` (the length budgets that
    :func:`planner.sortie.with_sortie_budgets` gives, at its reference height: the middle of the altitude band);
    ``invalid_value`` naming the vehicle's ``endurance_s``, or the wind's ``speed_m_s``, otherwise."""
    ref_alt_agl_m = 0.5 * (team.alt_min_agl_m + team.alt_max_agl_m)
    for u in team.uavs:
        try:
            sortie_length_budget_m(u, wind, ref_alt_agl_m)
        except InfeasibleRequestError as err:
            field = "wind.speed_m_s" if err.field == "wind_speed_m_s" else f"fleet.{u.uav_id}.endurance_s"
            raise ServiceError(Code.INVALID_VALUE, str(err).split(": ", 1)[-1], field, uav_id=u.uav_id) from None


def _area_points(state: IncidentState, vehicles: Mapping[str, FleetInput]) -> list[tuple[str, LonLat]]:
    """Every point the planning area must contain, each with a name for error messages."""
    points: list[tuple[str, LonLat]] = []
    for s in state.active_sectors():
        points += [(f"sector {s.sector_id!r}", p) for p in (*s.ring_lonlat, s.entry_lonlat, s.exit_lonlat)]
    if state.lkp is not None:
        points.append(("the LKP", state.lkp.lonlat))
    for uav_id, v in vehicles.items():
        for name, p in (("launch", v.launch_lonlat), ("recovery", v.recovery_lonlat)):
            if p is not None:
                points.append((f"vehicle {uav_id!r} {name} point", p))
    return points


def plan_area(
    state: IncidentState, vehicles: Mapping[str, FleetInput], area: AreaConfig, resolution_m: float
) -> tuple[GeoOrigin, GridSpec]:
    """Origin (south-west corner) and grid of the incident's planning area (module docstring)."""
    named = _area_points(state, vehicles)
    lon = np.array([p[1][0] for p in named])
    lat = np.array([p[1][1] for p in named])
    frame0 = frame_near(float(lon.min()), float(lat.min()), step_deg=0.001)  # any nearby metric frame will do
    xy = frame0.to_enu_m(lon, lat)
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    for z in state.nofly.values():
        c = _xy(frame0, z.centre_lonlat)
        lo, hi = np.minimum(lo, c - z.radius_m), np.maximum(hi, c + z.radius_m)
    dem_lo, dem_hi = _dem_extent(state, frame0, lo - area.margin_m, hi + area.margin_m)
    _check_inside(named, xy, dem_lo, dem_hi)
    pad_m = 1.0  # keeps points off the grid's edge, where the change of frame could move them just outside
    box_lo = np.maximum(lo - area.margin_m - pad_m, dem_lo)
    box_hi = np.minimum(hi + area.margin_m + pad_m, dem_hi)
    cells = np.ceil((box_hi - box_lo) / resolution_m - 1e-6)
    inside_dem = np.floor((dem_hi - box_lo) / resolution_m + 1e-6)  # the grid never reaches beyond the DEM
    n_x, n_y = (max(2, int(min(c, d))) for c, d in zip(cells, inside_dem, strict=True))
    sw_lon, sw_lat = frame0.to_wgs84_deg(box_lo[None, :])[0]
    return GeoOrigin(float(sw_lat), float(sw_lon)), GridSpec(0.0, 0.0, resolution_m, n_x, n_y)


def _dem_extent(
    state: IncidentState, frame: LocalFrame, want_lo: np.ndarray, want_hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box (in ``frame``) of the tiles overlapping the wanted box."""
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
    for tile in state.tiles.values():
        corners = frame.to_enu_m([p[0] for p in tile.footprint_lonlat], [p[1] for p in tile.footprint_lonlat])
        t_lo, t_hi = corners.min(axis=0), corners.max(axis=0)
        if np.all(t_lo <= want_hi) and np.all(want_lo <= t_hi):
            lo, hi = np.minimum(lo, t_lo), np.maximum(hi, t_hi)
    if not np.all(np.isfinite(lo)):
        raise ServiceError(Code.OUTSIDE_TERRAIN, "no DEM tile overlaps the sectors, LKP and launch points")
    return lo, hi


def _check_inside(named: list[tuple[str, LonLat]], xy: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
    tol_m = 1.0
    outside = np.any((xy < lo - tol_m) | (xy > hi + tol_m), axis=1)
    if outside.any():
        name, p = named[int(np.argmax(outside))]
        raise ServiceError(Code.OUTSIDE_TERRAIN, f"{name} at [{p[0]:.6f}, {p[1]:.6f}] lies beyond the DEM tiles")


def _grid_bounds_lonlat(frame: LocalFrame, grid: GridSpec) -> tuple[float, float, float, float]:
    x0, x1, y0, y1 = grid.extent_m
    corners = frame.to_wgs84_deg(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))
    return (
        float(corners[:, 0].min()),
        float(corners[:, 1].min()),
        float(corners[:, 0].max()),
        float(corners[:, 1].max()),
    )


def sector_outside_tiles(sector: SectorInput, tiles: Mapping[str, TileInput]) -> bool:
    """True when tiles exist and none overlaps the sector's bounding box (ingest-time check)."""
    return bool(tiles) and not any(t.overlaps(sector.bounds_lonlat()) for t in tiles.values())
