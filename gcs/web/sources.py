"""What the page shows that the daemon knows, through small read-only accessors (event loop only).

Each is one function so that a richer daemon can be plugged in without touching the page: :func:`belief_grid`
returns the belief a plan was made on today (the daemon's updated belief can replace it), and
:func:`vehicle_states` the registered vehicles with their link and last upload (live telemetry can add
positions).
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
    """The belief to draw: the latest plan's planning belief (the lost-person heatmap at the search start that
    the plan was made on), ``None`` before the first plan of this daemon's run."""
    planned = daemon.plan_beliefs.get(incident)
    if planned is None:
        return None
    h = planned.heatmap
    return BeliefGrid(
        np.asarray(h.probability, dtype=np.float64),
        h.grid,
        planned.origin,
        f"plan:{planned.plan_id}",
        f"planning belief of plan {planned.plan_id} (lost-person model at the search start)",
        float(h.outside_mass),
    )


def vehicle_states(daemon: Daemon, incident: str) -> list[dict[str, Any]]:
    """Per vehicle: ``uav_id``, ``autopilot``, ``source``, ``link`` (as in ``status``), ``position`` (``[lon, lat]``
    or ``None``) and ``position_source`` (``launch`` point or none: the daemon follows no telemetry yet)."""
    status = daemon.status(incident)
    out = []
    for v in status["fleet"]:
        out.append(
            {
                "uav_id": v["uav_id"],
                "autopilot": v["autopilot"],
                "source": v["source"],
                "link": v["link"],
                "position": v["launch"],
                "position_source": "launch" if v["launch"] else None,
            }
        )
    return out


def terrain_revision(daemon: Daemon, incident: str) -> int:
    """Changes whenever the assembled terrain (and so the hillshade) may: the incident's input revision."""
    return daemon.incidents.states[incident].revision
