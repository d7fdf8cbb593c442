"""The ``[planner]`` section: the UAV planner's parameters (``planner.params``)."""

from __future__ import annotations

from gcs.config.reader import TableReader, non_negative, positive
from planner.params import (
    AdamParams,
    DetectionModel,
    PlannerParams,
    PosParams,
    RiskParams,
    SensorParams,
    TilingParams,
)
from planner.seeding import SeedParams

# The planners ("risk": the paper's GP risk; "pos": the probability of success), planner.baselines.BASELINES
# and planner.patterns.PATTERNS, spelled out so that the configuration's layer stays light (a test keeps them
# equal); [planner] method is one of them
METHODS = ("risk", "pos", "no_uav", "manual", "rrt_star", "lawnmower", "parallel_track", "expanding_square",
           "sector_search")  # fmt: skip
DEFAULT_METHOD = "pos"  # what a request that names no method plans with ([planner] method in the configuration)


def parse_planner(p: TableReader, camera_fov_deg: float) -> PlannerParams:
    s, t = p.table("sensor"), p.table("tiling")
    with s.building():
        sensor = SensorParams(
            ground_lengthscale_m=s.number("ground_lengthscale_m", "m", positive, "> 0"),
            footprint_floor_m=s.number("footprint_floor_m", "m", positive, "> 0"),
            kappa=s.number("kappa", "(dimensionless)", positive, "> 0"),
            camera_fov_deg=camera_fov_deg,
            noise_floor=s.number("noise_floor", "(variance)", positive, "> 0"),
            noise_gain=s.number("noise_gain", "(variance)", non_negative, ">= 0"),
            noise_rate_per_m=s.number("noise_rate_per_m", "1/m", non_negative, ">= 0"),
            sample_spacing_m=s.number("sample_spacing_m", "m", positive, "> 0"),
            searcher_footprint_m=s.number("searcher_footprint_m", "m", positive, "> 0"),
            searcher_noise=s.number("searcher_noise", "(variance)", positive, "> 0"),
        )
    with t.building():
        tiling = TilingParams(
            single_tile_max_cells=t.integer("single_tile_max_cells", 1),
            tile_cells=t.integer("tile_cells", 16),
            halo_m=t.number("halo_m", "m", positive, "> 0"),
        )
    with p.building():
        return PlannerParams(
            sensor=sensor,
            risk=RiskParams(
                kind=p.text("risk", ("weighted", "paper")), mass_fraction=p.number("risk_mass_fraction", "")
            ),
            tiling=tiling,
            adam=AdamParams(
                max_iterations=p.integer("max_iterations"),
                time_budget_s=p.number("time_budget_s", "s", positive, "> 0"),
                lr_xy_m=p.number("learning_rate_xy_m", "m", positive, "> 0"),
                lr_alt=p.number("learning_rate_alt", "(logit)", positive, "> 0"),
                patience=p.integer("patience", 1),
            ),
            seeding=SeedParams(),
            seed_altitudes_m=p.numbers("seed_altitudes_m", "m"),
            nfz_margin_m=p.number("nfz_margin_m", "m", non_negative, ">= 0"),
            segment_length_m=p.number("segment_length_m", "m", positive, "> 0"),
            uav_sample_spacing_m=p.number("uav_sample_spacing_m", "m", positive, "> 0"),
            alpha_length=p.number("alpha_length", "", non_negative, ">= 0"),
            alpha_nfz=p.number("alpha_nfz", "", non_negative, ">= 0"),
            alpha_smooth=p.number("alpha_smooth", "", non_negative, ">= 0"),
            alpha_turn=p.number("alpha_turn", "", non_negative, ">= 0"),
            min_turn_radius_m=p.number("min_turn_radius_m", "m", non_negative, ">= 0"),
            length_target_fraction=p.number("length_target_fraction", "", lambda x: 0 < x <= 1, "in (0, 1]"),
            time_aware_heatmap=p.flag("time_aware_heatmap"),
            lawnmower_alt_agl_m=p.number("lawnmower_alt_agl_m", "m", positive, "> 0"),
            manual_alt_agl_m=p.number("manual_alt_agl_m", "m", positive, "> 0"),
            pos=_parse_pos(p, camera_fov_deg),
        )


def _parse_pos(p: TableReader, camera_fov_deg: float) -> PosParams:
    """``[planner] pos_*`` and ``[planner.detection]``: the POS planner and its detection model."""
    d = p.table("detection")
    with d.building():
        detection = DetectionModel(
            camera_fov_deg=camera_fov_deg,
            uav_p_max=d.number("uav_p_max", "(probability)"),
            uav_half_alt_m=d.number("uav_half_alt_m", "m", positive, "> 0"),
            searcher_radius_m=d.number("searcher_radius_m", "m", positive, "> 0"),
            searcher_p=d.number("searcher_p", "(probability)"),
            edge_softness=d.number("edge_softness", "(fraction of the footprint half-width)"),
        )
    with p.building():
        return PosParams(
            detection=detection,
            n_particles=p.integer("pos_particles", 1),
            sample_spacing_m=p.number("pos_sample_spacing_m", "m", positive, "> 0"),
            seed_altitudes_m=p.numbers("pos_seed_altitudes_m", "m"),
            seed_time_budget_s=p.number("pos_seed_time_budget_s", "s", positive, "> 0"),
            holdout=p.flag("pos_holdout"),
            follow_teams=p.flag("pos_follow_teams"),
        )
