"""What the page shows that the daemon knows, through small read-only accessors (event loop only).

Each is one function so that a richer daemon can be plugged in without touching the page: :func:`belief_grid`
returns the belief a plan was made on today (the daemon's updated belief can replace it), and
:func:`vehicle_states` the registered vehicles with their link and last upload, at their live position where
the daemon follows their telemetry (a ``Daemon.vehicle_states(incident)`` accessor), else at their launch point.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs.service.daemon import Daemon
from planner.grid import GridSpec
from planner.scenario import GeoOrigin


@dataclass(frozen=True, slots=True)
class BeliefGrid:
    """A probability per cell (``(n_y, n_x)``, row 0 south) on ``grid`` in the local frame at ``origin``.

    revision: changes whenever the values do (the PNG cache key). source: one line for the legend.
    """

    probability: NDArray[np.float64]
    grid: GridSpec
    origin: GeoOrigin
    revision: str
    source: str
    outside_mass: float


def belief_grid(daemon: Daemon, incident: str) -> BeliefGrid | None:
    """The belief to draw: the daemon's updated belief (``status``'s ``belief``: the lost-person particles
    reweighted by what was searched and the clues, at its ``at_utc``) where the incident has a clock, else the
    latest plan's planning belief (the heatmap the plan was made on: :class:`gcs.service.planwork.PlanBelief`);
    ``None`` before either exists."""
    updated = daemon.beliefs.get(incident)
    if updated is not None:
        return BeliefGrid(
            np.asarray(updated.cells, dtype=np.float64),
            updated.grid,
            updated.frame.origin,
            f"belief:{updated.revision}:{updated.at_s:.0f}",
            f"updated belief at {updated.at_utc} (searched, not found; clues): POS so far "
            f"{100.0 * updated.pos_so_far:.1f} %",
            float(updated.outside),
        )
    planned = daemon.plan_beliefs.get(incident)
    if planned is None:
        return None
    h = planned.heatmap
    return BeliefGrid(
        np.asarray(h.probability, dtype=np.float64),
        h.grid,
        planned.origin,
        f"plan:{planned.plan_id}",
        f"planning belief of plan {planned.plan_id} (the heatmap it was planned on, over its flight)",
        float(h.outside_mass),
    )


TELEMETRY_KEYS = ("alt_amsl_m", "alt_rel_m", "battery_fraction", "mission_current", "mission_total", "flight_mode",
                  "armed", "in_air", "link", "time_utc")  # fmt: skip


def vehicle_states(daemon: Daemon, incident: str) -> list[dict[str, Any]]:
    """Per vehicle: ``uav_id``, ``autopilot``, ``source``, ``link`` (as in ``status``), ``position`` (``[lon, lat]``
    or ``None``), ``position_source`` (``telemetry`` when the daemon follows the vehicle, else its ``launch``
    point) and ``telemetry`` (the followed state's fields, or ``None``)."""
    status = daemon.status(incident)
    live = daemon.vehicle_states(incident)  # the followed states (sar/<incident>/vehicle/<uav_id>/state)
    out = []
    for v in status["fleet"]:
        state = live.get(v["uav_id"]) or {}
        followed = state.get("lat_deg") is not None and state.get("lon_deg") is not None
        out.append(
            {
                "uav_id": v["uav_id"],
                "autopilot": v["autopilot"],
                "source": v["source"],
                "link": v["link"],
                "position": [state["lon_deg"], state["lat_deg"]] if followed else v["launch"],
                "position_source": "telemetry" if followed else ("launch" if v["launch"] else None),
                "telemetry": {k: state.get(k) for k in TELEMETRY_KEYS} if state else None,
            }
        )
    return out


def terrain_revision(daemon: Daemon, incident: str) -> int:
    """Changes whenever the assembled terrain (and so the hillshade) may: the incident's input revision."""
    return daemon.incidents.states[incident].revision
