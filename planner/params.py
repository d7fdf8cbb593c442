"""Parameters of the planning core, as plain frozen dataclasses (no torch, no I/O).

Kept apart from the modules that use them so that reading and validating a configuration does not load
the numerical stack: the command-line tools that only talk to the daemon start in a fraction of a second.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.errors import require
from planner.rrt import RrtParams
from planner.search_bound import hazard_area_per_m
from planner.seeding import SeedParams

if TYPE_CHECKING:
    from torch import Tensor

RISK_KINDS = ("weighted", "paper")
FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class SensorParams:
    """The GP measurement model.

    ground_lengthscale_m: ``l0``, correlation length of the ground field (lengthscale of the cells).
    footprint_floor_m: ``l_floor``, lengthscale of an observation from (almost) ground level.
    kappa: footprint-to-lengthscale factor.
    camera_fov_deg: full field of view of the downward camera.
    noise_floor: ``sigma_0^2``, noise variance of an observation at ground level.
    noise_gain, noise_rate_per_m: ``A`` and ``B`` of ``sigma^2(h) = sigma_0^2 + A (1 - exp(-B h))``.
    sample_spacing_m: path length one UAV sample stands for; a sample covering ``ds`` metres has its noise
        scaled by ``sample_spacing_m / ds`` so information is proportional to path length flown.
    searcher_footprint_m: effective half-width of what a searcher sees (sets its lengthscale).
    searcher_noise: noise variance of a searcher pseudo-measurement per ``sample_spacing_m``.
    """

    ground_lengthscale_m: float = 20.0
    footprint_floor_m: float = 3.0
    kappa: float = 1.0
    camera_fov_deg: float = 60.0
    noise_floor: float = 0.2
    noise_gain: float = 1.0
    noise_rate_per_m: float = 0.01
    sample_spacing_m: float = 10.0
    searcher_footprint_m: float = 10.0
    searcher_noise: float = 1.0

    def __post_init__(self) -> None:
        require(self.ground_lengthscale_m > 0, "planner.sensor.ground_lengthscale_m", "must be > 0 m")
        require(self.footprint_floor_m > 0, "planner.sensor.footprint_floor_m", "must be > 0 m")
        require(self.kappa > 0, "planner.sensor.kappa", "must be > 0")
        require(0 < self.camera_fov_deg < 170, "planner.sensor.camera_fov_deg", "must be in (0, 170) deg")
        require(self.noise_floor > 0, "planner.sensor.noise_floor", "must be > 0 (keeps S well conditioned)")
        require(self.noise_gain >= 0, "planner.sensor.noise_gain", "must be >= 0")
        require(self.noise_rate_per_m >= 0, "planner.sensor.noise_rate_per_m", "must be >= 0 per m")
        require(self.sample_spacing_m > 0, "planner.sensor.sample_spacing_m", "must be > 0 m")
        require(self.searcher_noise > 0, "planner.sensor.searcher_noise", "must be > 0")

    def lengthscale_m(self, alt_agl_m: Tensor) -> Tensor:
        """Horizontal lengthscale of an observation from ``alt_agl_m`` (a tensor; differentiable in altitude)."""
        half_tan = math.tan(math.radians(self.camera_fov_deg) / 2.0)
        return (self.footprint_floor_m**2 + (self.kappa * half_tan * alt_agl_m) ** 2) ** 0.5

    def noise_variance(self, alt_agl_m: Tensor) -> Tensor:
        """``sigma^2(h) = sigma_0^2 + A (1 - exp(-B h))`` for a tensor of heights."""
        return self.noise_floor + self.noise_gain * (1.0 - (-self.noise_rate_per_m * alt_agl_m).exp())

    def searcher_lengthscale_m(self) -> float:
        return math.sqrt(self.footprint_floor_m**2 + (self.kappa * self.searcher_footprint_m) ** 2)


@dataclass(frozen=True, slots=True)
class TilingParams:
    """single_tile_max_cells: up to this many cells the posterior is one exact dense GP.
    tile_cells: cells per tile beyond that; halo_m: truncation radius for UAV samples (they see far);
    fixed_halo_sigmas: truncation radius for searcher points, in units of their pair lengthscale."""

    single_tile_max_cells: int = 1000
    tile_cells: int = 64
    halo_m: float = 110.0
    fixed_halo_sigmas: float = 3.0


@dataclass(frozen=True, slots=True)
class RiskParams:
    """kind: ``weighted`` or ``paper``; mass_fraction: heatmap mass kept for ``weighted``;
    searcher_horizon_s: searcher track time (since the search start) that counts as known coverage;
    searcher_spacing_m: distance between searcher pseudo-measurements along a track."""

    kind: str = "weighted"
    mass_fraction: float = 0.999
    searcher_horizon_s: float = float("inf")
    searcher_spacing_m: float = 20.0

    def __post_init__(self) -> None:
        require(self.kind in RISK_KINDS, "planner.risk", f"must be one of {list(RISK_KINDS)}, got {self.kind!r}")
        require(0 < self.mass_fraction <= 1, "planner.risk_mass_fraction", "must be in (0, 1]")


@dataclass(frozen=True, slots=True)
class AdamParams:
    """max_iterations, time_budget_s: whichever ends first; lr_xy_m: step of horizontal variables (metres);
    lr_alt: step of the altitude variables (logit scale); patience: stop once the best feasible score has
    not improved by a further 0.1 % for this many iterations."""

    max_iterations: int = 400
    time_budget_s: float = 3.0
    lr_xy_m: float = 2.0
    lr_alt: float = 0.05
    patience: int = 200

    def __post_init__(self) -> None:
        require(self.max_iterations >= 0, "planner.max_iterations", "must be >= 0")
        require(self.time_budget_s > 0, "planner.time_budget_s", "must be > 0 s")
        require(self.lr_xy_m > 0 and self.lr_alt > 0, "planner.learning_rate_xy_m", "learning rates must be > 0")


@dataclass(frozen=True, slots=True)
class DynamicWalkerParams:
    """Coefficients of the dynamic model (paper values by default; SI units assumed)."""

    mass_kg: float = 70.0
    friction: float = 1e-3
    self_acceleration: float = 1e-5
    alpha: float = -5.0
    beta: float = 0.3
    time_step_s: float = 2.0
    mobile_time_scale_s: float = 0.0
    mobile_time_shape: float = 0.7183

    def __post_init__(self) -> None:
        require(self.mass_kg > 0, "lost_person.dynamic.mass_kg", f"must be > 0 kg, got {self.mass_kg} kg")
        require(self.friction >= 0, "lost_person.dynamic.friction", f"must be >= 0, got {self.friction}")
        require(
            0 < self.time_step_s <= 10,
            "lost_person.dynamic.time_step_s",
            f"must be in (0, 10] s, got {self.time_step_s} s",
        )
        require(
            self.mobile_time_scale_s >= 0,
            "lost_person.dynamic.mobile_time_scale_s",
            f"must be >= 0 s (0 = always mobile), got {self.mobile_time_scale_s} s",
        )
        require(
            self.mobile_time_shape > 0,
            "lost_person.dynamic.mobile_time_shape",
            f"must be > 0, got {self.mobile_time_shape}",
        )


@dataclass(frozen=True, slots=True)
class DetectionModel:
    """The planner's detection model (``[planner.detection]``).

    camera_fov_deg: full field of view of the downward camera; the footprint half-width is ``h tan(fov / 2)``.
    uav_p_max, uav_half_alt_m: per-pass detection ``p(h) = p_max 2^-(h / h_half)^2``.
    searcher_radius_m, searcher_p: ground searchers detect within this distance, with this probability per pass.
    edge_softness: width of the footprint's logistic edge, as a fraction of its half-width.
    """

    camera_fov_deg: float = 60.0
    uav_p_max: float = 0.95
    uav_half_alt_m: float = 70.0
    searcher_radius_m: float = 10.0
    searcher_p: float = 0.7
    edge_softness: float = 0.1

    def __post_init__(self) -> None:
        require(0 < self.camera_fov_deg < 170, "planner.detection.camera_fov_deg", "must be in (0, 170) deg")
        require(0 < self.uav_p_max < 1, "planner.detection.uav_p_max", "must be in (0, 1)")
        require(self.uav_half_alt_m > 0, "planner.detection.uav_half_alt_m", "must be > 0 m")
        require(self.searcher_radius_m > 0, "planner.detection.searcher_radius_m", "must be > 0 m")
        require(0 <= self.searcher_p < 1, "planner.detection.searcher_p", "must be in [0, 1)")
        require(0 < self.edge_softness <= 1, "planner.detection.edge_softness", "must be in (0, 1]")

    @property
    def best_alt_agl_m(self) -> float:
        """Where the sweep width peaks: ``h_half / sqrt(2 ln 2)``."""
        return self.uav_half_alt_m / math.sqrt(2.0 * math.log(2.0))

    @property
    def half_tan(self) -> float:
        return math.tan(math.radians(self.camera_fov_deg) / 2.0)

    def pass_probability(self, alt_agl_m: ArrayLike) -> FloatArray:
        """``p(h)``: probability that one pass over a person detects them."""
        return np.asarray(self.uav_p_max * np.exp2(-((np.asarray(alt_agl_m) / self.uav_half_alt_m) ** 2)))

    def pass_hazard(self, alt_agl_m: Tensor) -> Tensor:
        """``H(h) = -ln(1 - p(h))`` (a tensor; differentiable in altitude)."""
        p = self.uav_p_max * 2.0 ** (-((alt_agl_m / self.uav_half_alt_m) ** 2))
        return -((-p).log1p())

    def effort_rate(self, alt_agl_m: float) -> float:
        """Hazard x m^2 one metre of straight path lays down, ``2 h tan(fov / 2) H(h)``: where it is highest,
        a metre flown adds most to POS while the person is still unlikely to have been seen (Koopman's effort;
        it peaks lower than the sweep width, since repeated passes saturate)."""
        return float(hazard_area_per_m(np.asarray([alt_agl_m]), self.camera_fov_deg, self.pass_probability)[0])

    def sweep_width_m(self, alt_agl_m: ArrayLike) -> FloatArray:
        """Effective sweep width ``2 h tan(fov / 2) p(h)``: peaks at ``h = h_half / sqrt(2 ln 2)``."""
        h = np.asarray(alt_agl_m, dtype=np.float64)
        return np.asarray(2.0 * h * self.half_tan * self.pass_probability(h))


@dataclass(frozen=True, slots=True)
class PosParams:
    """The POS planner (``method = "pos"``): its detection model and how finely it looks.

    n_particles: lost-person particles the objective follows (a random subset of the walkers).
    sample_spacing_m: path length between the samples that accumulate detection hazard.
    seed_altitudes_m: altitudes at which the pattern and orienteering seeds are built and scored.
    seed_time_budget_s: seeds are built (best altitude first) until this much time has passed.
    holdout: the optimised plan is kept only if it also beats its seed on a second, independent draw of
        particles from the same belief (else the seed is returned): the optimiser must not fit one sample.
    follow_teams: a plan from a later time counts the ground teams' coverage still to come along their routes
        from where their tracks put them, at the pace they have been going (:mod:`planner.searcher_progress`),
        instead of by their schedule.
    """

    detection: DetectionModel = field(default_factory=DetectionModel)
    n_particles: int = 3000
    sample_spacing_m: float = 10.0
    seed_altitudes_m: tuple[float, ...] = (40.0, 60.0)
    seed_time_budget_s: float = 10.0
    holdout: bool = True
    follow_teams: bool = True

    def __post_init__(self) -> None:
        require(self.seed_time_budget_s > 0, "planner.pos_seed_time_budget_s", "must be > 0 s")
        require(self.n_particles >= 1, "planner.pos_particles", "must be >= 1")
        require(self.sample_spacing_m > 0, "planner.pos_sample_spacing_m", "must be > 0 m")
        require(len(self.seed_altitudes_m) >= 1, "planner.pos_seed_altitudes_m", "needs at least one altitude")


@dataclass(frozen=True, slots=True)
class PlannerParams:
    """Everything the UAV planner can be told (see ``[planner]`` in config/default.toml)."""

    sensor: SensorParams = field(default_factory=SensorParams)
    risk: RiskParams = field(default_factory=RiskParams)
    tiling: TilingParams = field(default_factory=TilingParams)
    adam: AdamParams = field(default_factory=AdamParams)
    rrt: RrtParams = field(default_factory=RrtParams)
    seeding: SeedParams = field(default_factory=SeedParams)
    seed_altitudes_m: tuple[float, ...] = (30.0, 45.0, 60.0)
    nfz_margin_m: float = 5.0
    segment_length_m: float = 80.0
    uav_sample_spacing_m: float = 20.0
    alpha_length: float = 300.0
    alpha_nfz: float = 1.0
    alpha_smooth: float = 1e-3
    alpha_turn: float = 0.2
    min_turn_radius_m: float = 15.0
    length_target_fraction: float = 0.97
    time_aware_heatmap: bool = True
    isotropic_weight: float = 0.5
    lawnmower_alt_agl_m: float = 60.0
    manual_alt_agl_m: float = 15.0
    smooth_sigma_cells: float = 1.0
    pos: PosParams = field(default_factory=PosParams)
