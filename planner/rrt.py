"""RRT and RRT* (Karaman & Frazzoli 2011) with caller-supplied sampling and validity.

Search, scoring and validity are kept apart (OMPL style): the caller passes ``sample(rng) -> (D,)`` and
``is_valid(points (m, D)) -> bool (m,)``; edges are valid when every point along them, spaced at most
``edge_resolution_m`` apart, is valid. All randomness comes from the ``rng`` passed in.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import require

FloatArray = NDArray[np.float64]
Sampler = Callable[[np.random.Generator], FloatArray]
Validity = Callable[[FloatArray], NDArray[np.bool_]]
StopFn = Callable[[], bool]


@dataclass(frozen=True, slots=True)
class RrtParams:
    """step_m: extension length; goal_bias: probability of sampling the goal; goal_tolerance_m: a node
    this close to the goal may connect to it; rewire_radius_m: RRT* neighbourhood (shrinks with the
    tree as ``gamma (log n / n)^(1/D)``, floored at ``step_m``); star: RRT* instead of plain RRT (which
    returns the first path found)."""

    step_m: float = 25.0
    goal_bias: float = 0.1
    goal_tolerance_m: float = 30.0
    max_iterations: int = 3000
    edge_resolution_m: float = 2.0
    rewire_radius_m: float = 120.0
    star: bool = False

    def __post_init__(self) -> None:
        require(self.step_m > 0, "planner.rrt.step_m", "must be > 0 m")
        require(0 <= self.goal_bias <= 1, "planner.rrt.goal_bias", "must be in [0, 1]")
        require(self.max_iterations >= 1, "planner.rrt.max_iterations", "must be >= 1")
        require(self.edge_resolution_m > 0, "planner.rrt.edge_resolution_m", "must be > 0 m")


@dataclass(frozen=True, slots=True)
class RrtResult:
    """path: ``(k, D)`` from start to goal or ``None``; nodes ``(n, D)``; parents ``(n,)`` (-1 at the root)."""

    path: FloatArray | None
    nodes: FloatArray
    parents: NDArray[np.int64]
    iterations: int

    @property
    def edges(self) -> list[tuple[FloatArray, FloatArray]]:
        return [(self.nodes[p], self.nodes[i]) for i, p in enumerate(self.parents) if p >= 0]


def edge_is_valid(a: FloatArray, b: FloatArray, is_valid: Validity, resolution_m: float) -> bool:
    """True when every point on the segment ``a-b`` at spacing <= ``resolution_m`` is valid."""
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / resolution_m)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return bool(np.all(is_valid(a + t * (b - a))))


def rrt(
    start: FloatArray,
    goal: FloatArray,
    sample: Sampler,
    is_valid: Validity,
    params: RrtParams,
    rng: np.random.Generator,
    should_stop: StopFn | None = None,
) -> RrtResult:
    """Grow a tree from ``start``; return the first (RRT) or the cheapest found (RRT*) path to ``goal``."""
    start, goal = np.asarray(start, dtype=np.float64), np.asarray(goal, dtype=np.float64)
    if not (is_valid(start[None])[0] and is_valid(goal[None])[0]):
        return RrtResult(None, start[None].copy(), np.array([-1]), 0)
    tree = _Tree(start, params.max_iterations + 1)
    best_goal: tuple[float, int] | None = None
    if edge_is_valid(start, goal, is_valid, params.edge_resolution_m):
        best_goal = (float(np.linalg.norm(goal - start)), 0)
    it = 0
    while it < params.max_iterations and not (best_goal is not None and not params.star):
        if should_stop is not None and should_stop():
            break
        it += 1
        target = goal if rng.random() < params.goal_bias else np.asarray(sample(rng), dtype=np.float64)
        new = _extend(tree, target, params, is_valid)
        if new is None:
            continue
        d_goal = float(np.linalg.norm(goal - tree.nodes[new]))
        if d_goal <= params.goal_tolerance_m and edge_is_valid(
            tree.nodes[new], goal, is_valid, params.edge_resolution_m
        ):
            cost = float(tree.cost[new]) + d_goal
            if best_goal is None or cost < best_goal[0]:
                best_goal = (cost, new)
    path = None if best_goal is None else np.vstack([tree.path_to(best_goal[1]), goal[None]])
    return RrtResult(path, tree.nodes[: tree.n].copy(), tree.parent[: tree.n].copy(), it)


class _Tree:
    def __init__(self, root: FloatArray, capacity: int) -> None:
        self.nodes = np.zeros((capacity, len(root)))
        self.parent = np.full(capacity, -1, dtype=np.int64)
        self.cost = np.zeros(capacity)
        self.nodes[0] = root
        self.n = 1

    def add(self, point: FloatArray, parent: int, cost: float) -> int:
        i = self.n
        self.nodes[i], self.parent[i], self.cost[i] = point, parent, cost
        self.n += 1
        return i

    def path_to(self, i: int) -> FloatArray:
        chain = []
        while i >= 0:
            chain.append(self.nodes[i])
            i = int(self.parent[i])
        return np.asarray(chain[::-1])


def _extend(tree: _Tree, target: FloatArray, p: RrtParams, is_valid: Validity) -> int | None:
    nodes = tree.nodes[: tree.n]
    dist = np.linalg.norm(nodes - target, axis=1)
    near = int(np.argmin(dist))
    step = target - nodes[near]
    length = float(dist[near])
    if length < 1e-9:
        return None
    new = nodes[near] + step * min(1.0, p.step_m / length)
    if not edge_is_valid(nodes[near], new, is_valid, p.edge_resolution_m):
        return None
    if not p.star:
        return tree.add(new, near, float(tree.cost[near]) + float(np.linalg.norm(new - nodes[near])))
    return _add_with_rewiring(tree, new, near, p, is_valid)


def _add_with_rewiring(tree: _Tree, new: FloatArray, near: int, p: RrtParams, is_valid: Validity) -> int:
    nodes = tree.nodes[: tree.n]
    dim = nodes.shape[1]
    radius = max(p.step_m, p.rewire_radius_m * (np.log(tree.n + 1) / (tree.n + 1)) ** (1.0 / dim))
    d = np.linalg.norm(nodes - new, axis=1)
    neighbours = np.flatnonzero(d <= radius)
    best, best_cost = near, float(tree.cost[near] + d[near])
    for j in neighbours[np.argsort(tree.cost[neighbours] + d[neighbours])]:
        c = float(tree.cost[j] + d[j])
        if c >= best_cost:
            break
        if edge_is_valid(nodes[j], new, is_valid, p.edge_resolution_m):
            best, best_cost = int(j), c
            break
    i = tree.add(new, best, best_cost)
    for j in neighbours:
        c = best_cost + float(d[j])
        if c < tree.cost[j] and edge_is_valid(new, nodes[j], is_valid, p.edge_resolution_m):
            _reparent(tree, int(j), i, c)
    return i


def _reparent(tree: _Tree, j: int, parent: int, cost: float) -> None:
    """Attach ``j`` to ``parent`` and lower the cost of its whole subtree by the same amount."""
    delta = tree.cost[j] - cost
    tree.parent[j] = parent
    stack = [j]
    parents = tree.parent[: tree.n]
    while stack:
        k = stack.pop()
        tree.cost[k] -= delta
        stack.extend(np.flatnonzero(parents == k).tolist())


def shortcut(path: FloatArray, is_valid: Validity, resolution_m: float) -> FloatArray:
    """Greedy shortcutting: from each kept vertex jump to the farthest vertex visible in a straight line."""
    keep = [0]
    i = 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and not edge_is_valid(path[i], path[j], is_valid, resolution_m):
            j -= 1
        keep.append(j)
        i = j
    return np.asarray(path[keep])
