"""Orienteering seeds: every UAV with a budget gets somewhere to go."""

from __future__ import annotations

import numpy as np

from planner.seeding import team_routes


def test_uavs_launching_and_landing_at_one_point_each_get_sites() -> None:
    # one cluster of sites close together: greedy insertion alone gives the whole cluster to the first UAV
    # (each next site costs it little), leaving the others to fly from the staging point to itself
    rng = np.random.default_rng(0)
    sites = np.array([600.0, 600.0]) + rng.uniform(-60.0, 60.0, (12, 2))
    values = np.ones(len(sites))
    staging = np.zeros((3, 2))
    routes = team_routes(staging, staging, np.full(3, 5000.0), sites, values)
    assert all(len(r) >= 3 for r in routes)  # start, at least one site, end
    assert all(np.ptp(r, axis=0).max() > 100.0 for r in routes)
    visited = np.vstack([r[1:-1] for r in routes])
    assert len(visited) == len(sites)  # the budgets allow every site, each once
    assert len({tuple(p) for p in visited}) == len(sites)


def test_a_route_is_unchanged_where_no_uav_is_left_out() -> None:
    sites = np.array([[100.0, 0.0], [0.0, 100.0]])
    starts = np.array([[0.0, 0.0], [0.0, 0.0]])
    ends = np.array([[200.0, 0.0], [0.0, 200.0]])
    routes = team_routes(starts, ends, np.full(2, 1000.0), sites, np.ones(2))
    assert [len(r) for r in routes] == [3, 3]
