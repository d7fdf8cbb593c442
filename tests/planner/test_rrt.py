"""RRT / RRT*: valid edges, seeded determinism, stop callable, shortcutting."""

from __future__ import annotations

import numpy as np
import pytest

from planner.rrt import RrtParams, edge_is_valid, rrt, shortcut

CENTRES = np.array([[150.0, 150.0], [260.0, 90.0]])
RADII = np.array([60.0, 40.0])


def valid(points: np.ndarray) -> np.ndarray:
    p = np.atleast_2d(points)
    inside = np.all((p[:, :2] >= 0) & (p[:, :2] <= 400), axis=1) & (p[:, 2] >= 15) & (p[:, 2] <= 120)
    clear = (np.linalg.norm(p[:, None, :2] - CENTRES[None], axis=2) > RADII[None]).all(axis=1)
    return inside & clear


def sample(rng: np.random.Generator) -> np.ndarray:
    return rng.uniform([0, 0, 15], [400, 400, 120])


START, GOAL = np.array([20.0, 20.0, 30.0]), np.array([380.0, 300.0, 30.0])


@pytest.mark.parametrize("star", [False, True])
def test_every_edge_of_the_tree_and_the_path_is_valid(star: bool) -> None:
    params = RrtParams(star=star, max_iterations=800)
    result = rrt(START, GOAL, sample, valid, params, np.random.default_rng(3))
    assert result.path is not None
    assert np.allclose(result.path[0], START) and np.allclose(result.path[-1], GOAL)
    for a, b in result.edges:
        assert edge_is_valid(a, b, valid, 0.5)
    for a, b in zip(result.path[:-1], result.path[1:], strict=True):
        assert edge_is_valid(a, b, valid, 0.5)


def test_same_seed_same_tree_and_different_seed_different() -> None:
    params = RrtParams(max_iterations=300, star=True)
    a = rrt(START, GOAL, sample, valid, params, np.random.default_rng(5))
    b = rrt(START, GOAL, sample, valid, params, np.random.default_rng(5))
    c = rrt(START, GOAL, sample, valid, params, np.random.default_rng(6))
    assert np.array_equal(a.nodes, b.nodes) and np.array_equal(a.parents, b.parents)
    assert not np.array_equal(a.nodes[: len(c.nodes)], c.nodes[: len(a.nodes)])


def test_should_stop_is_honoured() -> None:
    calls = []

    def stop() -> bool:
        calls.append(1)
        return len(calls) > 25

    result = rrt(START, GOAL, sample, valid, RrtParams(star=True, max_iterations=5000), np.random.default_rng(0), stop)
    assert result.iterations == 25


def test_rrt_star_and_shortcuts_give_shorter_paths() -> None:
    def length(p: np.ndarray) -> float:
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())

    plain = rrt(START, GOAL, sample, valid, RrtParams(max_iterations=2000), np.random.default_rng(1)).path
    star = rrt(START, GOAL, sample, valid, RrtParams(max_iterations=2000, star=True), np.random.default_rng(1)).path
    assert plain is not None and star is not None
    assert length(star) < length(plain)
    taut = shortcut(star, valid, 1.0)
    assert length(taut) <= length(star) + 1e-9
    assert length(taut) >= np.linalg.norm(GOAL - START)


def test_unreachable_goal_gives_no_path() -> None:
    walled = np.array([380.0, 380.0, 30.0])

    def boxed(points: np.ndarray) -> np.ndarray:
        p = np.atleast_2d(points)
        return valid(p) & ~((np.abs(p[:, 0] - 380) < 30) & (np.abs(p[:, 1] - 380) < 30) & (np.abs(p[:, 0] - 380) > 10))

    result = rrt(START, walled, sample, boxed, RrtParams(max_iterations=300), np.random.default_rng(0))
    assert result.path is None
