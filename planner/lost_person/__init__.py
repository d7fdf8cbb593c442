"""Lost-person Monte Carlo models behind one interface (:class:`LostPersonModel`)."""

from planner.lost_person.agent import AgentBasedModel, AgentParams
from planner.lost_person.base import LostPersonModel, WalkerTracks, snapshot_times_s
from planner.lost_person.dynamic import DynamicWalkerModel
from planner.lost_person.heatmap import Heatmap, heatmap_from_positions, heatmap_over_window, window_positions
from planner.lost_person.ring import RingDistanceModel, RingDistanceParams
from planner.params import DynamicWalkerParams

__all__ = [
    "AgentBasedModel",
    "AgentParams",
    "DynamicWalkerModel",
    "DynamicWalkerParams",
    "Heatmap",
    "LostPersonModel",
    "RingDistanceModel",
    "RingDistanceParams",
    "WalkerTracks",
    "heatmap_from_positions",
    "heatmap_over_window",
    "snapshot_times_s",
    "window_positions",
]
