"""What a vehicle's sortie must fit: its endurance less the reserve, its airframe limits, and the wind.

The mission checks (:mod:`gcs.mission.checks`) time the sortie along the produced items with these figures.
:func:`sortie_limits` is the one place they are taken from the configuration:

- ``endurance_s``: the ``[[fleet]]`` entry's (the registered aircraft: its own key or ``[fleet_defaults]``),
  else the ``[[uav.vehicles]]`` entry's of the same ``uav_id``, else none (inf: air time is measured and
  reported but not limited);
- ``reserve_fraction`` and ``limits``: the ``[[uav.vehicles]]`` entry's, else the ``[uav]`` defaults;
- ``wind``: ``[scenario] wind_speed_m_s`` / ``wind_from_deg``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Protocol

from gcs.config.scenario import ScenarioConfig, UavDefaults
from gcs.outputs.plan_geojson import PlanDocument
from planner.flight import VehicleLimits, Wind


class _Registered(Protocol):
    """What is read of a ``[[fleet]]`` vehicle (``gcs.config.fleet.VehicleConfig``)."""

    @property
    def uav_id(self) -> str: ...


@dataclass(frozen=True, slots=True)
class SortieLimits:
    """One vehicle's sortie limits: it may stay airborne ``endurance_s * (1 - reserve_fraction)`` seconds
    (``endurance_s`` inf: no limit) in ``wind``, within its airframe ``limits``."""

    endurance_s: float = math.inf
    reserve_fraction: float = 0.2
    limits: VehicleLimits = field(default_factory=VehicleLimits)
    wind: Wind = field(default_factory=Wind)

    def __post_init__(self) -> None:
        if math.isnan(self.endurance_s) or self.endurance_s <= 0:
            raise ValueError(f"endurance_s must be > 0 s, got {self.endurance_s}")
        if not 0 <= self.reserve_fraction < 1:
            raise ValueError(f"reserve_fraction must be in [0, 1), got {self.reserve_fraction}")

    @property
    def air_time_budget_s(self) -> float:
        """The longest sortie allowed: the endurance less its reserve."""
        return self.endurance_s * (1.0 - self.reserve_fraction)

    @property
    def reserve_s(self) -> float:
        return self.endurance_s * self.reserve_fraction if math.isfinite(self.endurance_s) else math.inf


def sortie_limits(
    scenario: ScenarioConfig, fleet: Iterable[_Registered], uav_ids: Iterable[str]
) -> dict[str, SortieLimits]:
    """The :class:`SortieLimits` of each of ``uav_ids`` (see the module docstring for where each figure comes
    from). ``fleet`` entries are read for ``uav_id`` and, when they have one, a positive ``endurance_s``."""
    registered: Mapping[str, _Registered] = {v.uav_id: v for v in fleet}
    planned = {u.uav_id: u for u in scenario.uav_team.uavs}
    defaults = scenario.uav_defaults
    out = {}
    for uav_id in uav_ids:
        spec = planned.get(uav_id)
        endurance = getattr(registered.get(uav_id), "endurance_s", None)
        if not (isinstance(endurance, int | float) and endurance > 0):
            endurance = spec.endurance_s if spec is not None else math.inf
        out[uav_id] = SortieLimits(
            endurance_s=float(endurance),
            reserve_fraction=spec.reserve_fraction if spec is not None else defaults.reserve_fraction,
            limits=spec.limits if spec is not None else defaults.limits,
            wind=scenario.wind,
        )
    return out


def plan_sortie_limits(doc: PlanDocument, uav_id: str, endurance_s: float, defaults: UavDefaults) -> SortieLimits:
    """The limits a stored plan was made under (its wind, the path's airframe limits and reserve share, else
    ``defaults``, the config's ``[uav]``) with the registered vehicle's ``endurance_s``: what the daemon checks
    the converted items against."""
    record = doc.uav(uav_id)
    reserve = defaults.reserve_fraction
    if record.reserve_s is not None and record.endurance_s:
        reserve = record.reserve_s / record.endurance_s
    return SortieLimits(endurance_s, reserve, record.limits or defaults.limits, doc.wind or Wind())
