"""The ``[service]`` section: the command-post daemon (``sar-gcs serve``)."""

from __future__ import annotations

from dataclasses import dataclass

from gcs.config.reader import TableReader, check_identifier, non_negative, positive
from gcs.errors import ConfigError

RESERVED_INCIDENT_IDS = ("daemon",)


@dataclass(frozen=True, slots=True)
class AreaConfig:
    """How the daemon derives an incident's planning area (see ``docs/api.md``)."""

    margin_m: float
    max_fill_fraction: float


@dataclass(frozen=True, slots=True)
class LimitsConfig:
    """Bounds on what a request may make the daemon do."""

    max_payload_bytes: int
    max_dem_pixels: int
    max_grid_cells: int
    max_time_limit_s: float
    max_items_per_kind: int
    ingest_queue_depth: int
    plan_queue_depth: int


@dataclass(frozen=True, slots=True)
class SubjectCategory:
    """Ring-model statistics for one lost-person subject category (``lkp`` property ``subject_category``)."""

    category: str
    distance_quantiles_km: tuple[float, ...]
    mobile_time_scale_s: float
    mobile_time_shape: float


@dataclass(frozen=True, slots=True)
class CaltopoConfig:
    """``[service.caltopo]``: what CalTopo/SARTopo Assignments and Markers become (``docs/api.md``).

    resource_speeds_m_s: ``(RESOURCE_TYPE upper-case, searcher speed m/s)`` pairs.
    """

    default_team_size: int
    default_speed_m_s: float
    resource_speeds_m_s: tuple[tuple[str, float], ...]
    lkp_words: tuple[str, ...]
    nofly_words: tuple[str, ...]
    nofly_marker_radius_m: float

    def speed_of(self, resource_type: str) -> float | None:
        """The searcher speed of ``resource_type`` (case-insensitive), ``None`` if the table has none."""
        wanted = resource_type.strip().upper()
        return next((v for k, v in self.resource_speeds_m_s if k == wanted), None)


@dataclass(frozen=True, slots=True)
class TracksConfig:
    """``[service.tracks]``: defaults of the ``tracks`` and ``clues`` inputs that no other section has (a track's
    detection defaults are ``[evaluation] searcher_radius_m``/``searcher_p`` and ``[uav] camera_fov_deg``)."""

    clue_sigma_m: float


@dataclass(frozen=True, slots=True)
class TelemetryConfig:
    """``[service.telemetry]``: following the vehicles (``docs/api.md``, "Vehicle state").

    follow: follow every known vehicle's telemetry, publish ``sar/<incident>/vehicle/<uav_id>/state`` and record
        its flown tracks.
    position_rate_hz: the position rate asked of each vehicle (a modest one leaves the link to mission transfers).
    publish_interval_s: the least time between two states of one vehicle (>= 0.5 s: at most 2 Hz).
    idle_publish_interval_s: a vehicle whose state has not changed is published again this often.
    track_interval_s, track_min_move_m: a flown track gets a point at most this often, and only once the vehicle
        has moved this far (3-D) from the last one.
    track_flush_interval_s: a flown track's new points are stored in one batch this often (and when a sortie ends).
    """

    follow: bool
    position_rate_hz: float
    publish_interval_s: float
    idle_publish_interval_s: float
    track_interval_s: float
    track_min_move_m: float
    track_flush_interval_s: float


@dataclass(frozen=True, slots=True)
class ServiceConfig:
    """The command-post daemon: identity, owned incidents, persistence, planning and upload switches."""

    daemon_id: str
    incidents: tuple[str, ...]
    data_dir: str
    auto_plan: bool
    auto_plan_debounce_s: float
    auto_upload: bool
    auto_replan: bool
    replan_belief_threshold: float
    replan_time_limit_s: float
    clock_rate: float
    plan_queue_policy: str
    max_parallel_plans: int
    prepare_debounce_s: float
    progress_interval_s: float
    upload_timeout_s: float
    shutdown_timeout_s: float
    area: AreaConfig
    limits: LimitsConfig
    subject_categories: tuple[SubjectCategory, ...]
    caltopo: CaltopoConfig
    tracks: TracksConfig
    telemetry: TelemetryConfig


def parse_service(s: TableReader) -> ServiceConfig:
    incidents = s.strings("incidents")
    for i, incident in enumerate(incidents):
        check_identifier(incident, f"{s.key('incidents')}[{i}]")
        if incident in RESERVED_INCIDENT_IDS:
            raise ConfigError(f"{s.key('incidents')}[{i}]", f"{incident!r} is reserved (key sar/daemon/...)")
    if len(set(incidents)) != len(incidents):
        raise ConfigError(s.key("incidents"), f"must be unique, got {list(incidents)}")
    data_dir = s.text("data_dir")
    if not data_dir:
        raise ConfigError(s.key("data_dir"), "must name a directory")
    return ServiceConfig(
        daemon_id=check_identifier(s.text("daemon_id"), s.key("daemon_id")),
        incidents=incidents,
        data_dir=data_dir,
        auto_plan=s.flag("auto_plan"),
        auto_plan_debounce_s=s.number("auto_plan_debounce_s", "s", non_negative, ">= 0"),
        auto_upload=s.flag("auto_upload"),
        auto_replan=s.flag("auto_replan"),
        replan_belief_threshold=s.number("replan_belief_threshold", "(distance)", lambda x: 0 <= x <= 1, "in [0, 1]"),
        replan_time_limit_s=s.number("replan_time_limit_s", "s", positive, "> 0"),
        clock_rate=s.number("clock_rate", "(wall seconds per second)", positive, "> 0"),
        plan_queue_policy=s.text("plan_queue_policy", ("queue", "reject")),
        max_parallel_plans=s.integer("max_parallel_plans", 1),
        prepare_debounce_s=s.number("prepare_debounce_s", "s", non_negative, ">= 0"),
        progress_interval_s=s.number("progress_interval_s", "s", non_negative, ">= 0"),
        upload_timeout_s=s.number("upload_timeout_s", "s", positive, "> 0"),
        shutdown_timeout_s=s.number("shutdown_timeout_s", "s", positive, "> 0"),
        area=_parse_area(s.table("area")),
        limits=_parse_limits(s.table("limits")),
        subject_categories=_parse_categories(s),
        caltopo=parse_caltopo(s.table("caltopo")),
        tracks=TracksConfig(clue_sigma_m=s.table("tracks").number("clue_sigma_m", "m", positive, "> 0")),
        telemetry=parse_telemetry(s.table("telemetry")),
    )


def parse_telemetry(t: TableReader) -> TelemetryConfig:
    return TelemetryConfig(
        follow=t.flag("follow"),
        position_rate_hz=t.number("position_rate_hz", "Hz", positive, "> 0"),
        publish_interval_s=t.number("publish_interval_s", "s", lambda v: v >= 0.5, ">= 0.5 (at most 2 Hz)"),
        idle_publish_interval_s=t.number("idle_publish_interval_s", "s", positive, "> 0"),
        track_interval_s=t.number("track_interval_s", "s", positive, "> 0"),
        track_min_move_m=t.number("track_min_move_m", "m", non_negative, ">= 0"),
        track_flush_interval_s=t.number("track_flush_interval_s", "s", positive, "> 0"),
    )


def _parse_area(a: TableReader) -> AreaConfig:
    return AreaConfig(
        margin_m=a.number("margin_m", "m", non_negative, ">= 0"),
        max_fill_fraction=a.number("max_fill_fraction", "(fraction)", lambda x: 0 <= x < 1, "in [0, 1)"),
    )


def _parse_limits(lim: TableReader) -> LimitsConfig:
    return LimitsConfig(
        max_payload_bytes=lim.integer("max_payload_bytes", 1024),
        max_dem_pixels=lim.integer("max_dem_pixels", 4),
        max_grid_cells=lim.integer("max_grid_cells", 4),
        max_time_limit_s=lim.number("max_time_limit_s", "s", positive, "> 0"),
        max_items_per_kind=lim.integer("max_items_per_kind", 1),
        ingest_queue_depth=lim.integer("ingest_queue_depth", 1),
        plan_queue_depth=lim.integer("plan_queue_depth", 0),
    )


def parse_caltopo(c: TableReader) -> CaltopoConfig:
    speeds = []
    for r in c.tables("resource_speeds", {"resource_type", "speed_m_s"}):
        name = r.text("resource_type").strip().upper()
        if not name:
            raise ConfigError(r.key("resource_type"), "must name a CalTopo resourceType")
        speeds.append((name, r.number("speed_m_s", "m/s", positive, "> 0")))
    names = [n for n, _ in speeds]
    if len(names) != len(set(names)):
        raise ConfigError(c.key("resource_speeds"), f"resource_type values must be unique, got {names}")
    return CaltopoConfig(
        default_team_size=c.integer("default_team_size", 0),
        default_speed_m_s=c.number("default_speed_m_s", "m/s", positive, "> 0"),
        resource_speeds_m_s=tuple(speeds),
        lkp_words=c.strings("lkp_words"),
        nofly_words=c.strings("nofly_words"),
        nofly_marker_radius_m=c.number("nofly_marker_radius_m", "m", positive, "> 0"),
    )


_CATEGORY_FIELDS = {"category", "distance_quantiles_km", "mobile_time_scale_s", "mobile_time_shape"}


def _parse_categories(s: TableReader) -> tuple[SubjectCategory, ...]:
    out = []
    for c in s.tables("subject_categories", _CATEGORY_FIELDS):
        quantiles = c.numbers("distance_quantiles_km", "km", 4)
        if not all(0 < a < b for a, b in zip(quantiles, quantiles[1:], strict=False)) or quantiles[0] <= 0:
            raise ConfigError(c.key("distance_quantiles_km"), f"must be increasing positive km, got {list(quantiles)}")
        out.append(
            SubjectCategory(
                category=c.text("category"),
                distance_quantiles_km=quantiles,
                mobile_time_scale_s=c.number("mobile_time_scale_s", "s", positive, "> 0"),
                mobile_time_shape=c.number("mobile_time_shape", "(dimensionless)", positive, "> 0"),
            )
        )
    names = [c.category for c in out]
    if len(names) != len(set(names)):
        raise ConfigError(s.key("subject_categories"), f"category values must be unique, got {names}")
    return tuple(out)
