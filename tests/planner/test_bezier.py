"""Bezier chains: evaluation, derivatives, length, bending energy, the C1 and altitude-bound parametrisation."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from planner import bezier
from planner import chain as chain_ops
from planner.chain import Chain
from planner.safety import dense_samples, segment_samples

PLANAR = np.array([[0.0, 0.0], [10.0, 20.0], [30.0, -5.0], [40.0, 10.0]])


def test_end_points_and_end_derivatives() -> None:
    assert np.allclose(bezier.evaluate(PLANAR, np.array([0.0, 1.0])), PLANAR[[0, 3]])
    d = bezier.derivative(PLANAR, np.array([0.0, 1.0]))
    assert np.allclose(d, 3 * np.array([PLANAR[1] - PLANAR[0], PLANAR[3] - PLANAR[2]]))


def test_derivative_matches_finite_differences() -> None:
    rng = np.random.default_rng(0)
    cp = rng.uniform(0, 100, (10, 3))  # three segments
    u = rng.uniform(0.05, 2.95, 50)
    h = 1e-6
    fd = (bezier.evaluate(cp, u + h) - bezier.evaluate(cp, u - h)) / (2 * h)
    assert np.allclose(bezier.derivative(cp, u), fd, atol=1e-5)


def test_arc_length_lies_between_chord_and_control_polygon() -> None:
    length = bezier.arc_length(PLANAR)
    assert length == pytest.approx(45.548, abs=1e-3)  # planner-math 6
    chord = np.linalg.norm(PLANAR[3] - PLANAR[0])
    polygon = np.linalg.norm(np.diff(PLANAR, axis=0), axis=1).sum()
    assert chord <= length <= polygon
    dense = bezier.sample_uniform(PLANAR, 20000)
    assert length == pytest.approx(np.linalg.norm(np.diff(dense, axis=0), axis=1).sum(), rel=1e-6)
    torch_length = chain_ops.arc_length(torch.tensor(np.column_stack([PLANAR, np.zeros(4)])))
    assert float(torch_length) == pytest.approx(length, rel=1e-5)


def test_bending_energy_closed_form_matches_quadrature() -> None:
    rng = np.random.default_rng(1)
    cp = rng.uniform(0, 50, (7, 3))
    t = np.linspace(0, 1, 20001)
    energy = 0.0
    for seg in bezier.segments(cp):
        a = seg[0] - 2 * seg[1] + seg[2]
        c = seg[1] - 2 * seg[2] + seg[3]
        second = 6 * ((1 - t)[:, None] * a + t[:, None] * c)
        energy += np.trapezoid(np.sum(second**2, axis=1), t)
    assert float(chain_ops.bending_energy(torch.tensor(cp))) == pytest.approx(energy, rel=1e-6)


def test_chain_parametrisation_is_c1_and_keeps_altitude_within_limits() -> None:
    rng = np.random.default_rng(2)
    chain = Chain(np.array([0.0, 0.0]), np.array([300.0, 50.0]), 15.0, 120.0)
    cp0 = bezier.polyline_to_chain(np.column_stack([np.linspace(0, 300, 6), np.linspace(0, 50, 6), np.full(6, 40.0)]))
    v = chain.variables_from_control_points(cp0)
    assert np.allclose(chain.control_points(v).detach().numpy(), cp0, atol=1e-6)
    for _ in range(20):  # whatever the optimiser does to the variables
        with torch.no_grad():
            for t in v.parameters():
                t.add_(torch.tensor(rng.normal(0, 5.0, t.shape)))
        cp = chain.control_points(v).detach().numpy()
        assert bezier.is_c1(cp)
        assert cp[:, 2].min() >= 15.0 - 1e-9 and cp[:, 2].max() <= 120.0 + 1e-9
        assert np.allclose(cp[0, :2], [0.0, 0.0]) and np.allclose(cp[-1, :2], [300.0, 50.0])
        alt = bezier.sample_uniform(cp, 200)[:, 2]  # convex hull: the curve stays within the bounds too
        assert alt.min() >= 15.0 - 1e-9 and alt.max() <= 120.0 + 1e-9


def test_samples_stand_for_the_path_length_they_cover() -> None:
    cp = torch.tensor(bezier.polyline_to_chain(np.array([[0.0, 0.0, 30.0], [100.0, 0.0, 30.0], [100.0, 80.0, 30.0]])))
    counts = chain_ops.sample_plan(cp.numpy(), 10.0)
    pts, ds = chain_ops.sample(cp, counts)
    assert len(pts) == int(counts.sum())
    assert float(ds.sum()) == pytest.approx(float(chain_ops.arc_length(cp)), rel=0.02)


def test_curvature_of_a_circle_arc() -> None:
    k = 0.5522847498  # cubic approximation of a quarter circle of radius 50 m
    r = 50.0
    cp = torch.tensor([[r, 0.0, 30.0], [r, k * r, 30.0], [k * r, r, 30.0], [0.0, r, 30.0]], dtype=torch.float64)
    kappa = chain_ops.curvature(cp, torch.tensor([9]))
    assert torch.allclose(kappa, torch.full((9,), 1.0 / r, dtype=torch.float64), rtol=1e-2)  # cubic is not a circle


def test_dense_samples_are_step_apart_share_each_joint_and_end_on_the_curve() -> None:
    """The exact checks' samples (``planner.safety.dense_samples``): no two consecutive samples farther apart
    horizontally than the step (so a clearance of half a step holds for the whole curve), each segment's
    samples at equal parameter steps, every joint once."""
    rng = np.random.default_rng(11)
    for _ in range(50):
        n_seg = int(rng.integers(1, 12))
        cp = np.cumsum(rng.normal(0.0, rng.uniform(1.0, 60.0), (3 * n_seg + 1, 3)), axis=0)
        step = float(rng.choice([0.5, 1.0, 5.0]))
        dense = dense_samples(cp, step)
        assert np.allclose(dense[0], cp[0]) and np.allclose(dense[-1], cp[-1])
        assert np.linalg.norm(np.diff(dense[:, :2], axis=0), axis=1).max() <= step + 1e-9
        seg, which, t = segment_samples(cp, step)
        assert np.all(np.diff(which) >= 0) and len(which) == len(dense)
        for k in range(n_seg):  # the first sample of a later segment is the previous one's end: not repeated
            ts = t[which == k]
            assert ts[-1] == 1.0 and (ts[0] == 0.0) == (k == 0) and np.allclose(np.diff(ts), np.diff(ts)[0])
