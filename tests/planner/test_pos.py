"""The POS objective: one pass detects with p(h) inside the swath, passes saturate, the searchers count,
moving people are seen where they are when the UAV passes, and the gradient points toward the people."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from planner import chain as chain_ops
from planner.lost_person import WalkerTracks
from planner.params import DetectionModel
from planner.pos import Particles, make_particles, plan_pos, pos, uav_hazard
from planner.searcher import SearcherTrack

DET = DetectionModel()


def straight(y_m: float, alt_agl_m: float, x0_m: float = 0.0, x1_m: float = 400.0, n_seg: int = 5) -> torch.Tensor:
    xs = np.linspace(x0_m, x1_m, 3 * n_seg + 1)
    cp = np.column_stack([xs, np.full_like(xs, y_m), np.full_like(xs, alt_agl_m)])
    return torch.tensor(cp, requires_grad=True)


def still(points_enu_m: np.ndarray, hazard: np.ndarray | None = None) -> Particles:
    n = len(points_enu_m)
    return Particles(
        np.array([0.0]),
        torch.tensor(np.asarray(points_enu_m, dtype=np.float64)[None]),
        torch.full((n,), 1.0 / n, dtype=torch.float64),
        torch.tensor(np.zeros(n) if hazard is None else hazard),
    )


def detected(cp: torch.Tensor, particles: Particles, speed_m_s: float = 8.0) -> np.ndarray:
    counts = chain_ops.sample_plan(cp.detach().numpy(), 5.0, 64)
    return (1.0 - torch.exp(-uav_hazard(cp, counts, speed_m_s, particles, DET))).detach().numpy()


@pytest.mark.parametrize("alt_agl_m", [30.0, 60.0, 100.0])
def test_one_pass_detects_with_the_pass_probability_inside_the_swath_only(alt_agl_m: float) -> None:
    half = alt_agl_m * DET.half_tan
    people = np.array([[200.0, 0.0], [200.0, 0.5 * half], [200.0, -0.5 * half], [200.0, 1.6 * half]])
    p = detected(straight(0.0, alt_agl_m), still(people))
    assert p[:3] == pytest.approx(np.full(3, DET.pass_probability(alt_agl_m)), rel=0.03)
    assert p[3] < 0.01


def test_passes_saturate_as_independent_looks() -> None:
    people = np.array([[200.0, 0.0]])
    one = straight(0.0, 60.0)
    back_and_forth = torch.cat([one[:-1], torch.flip(one, [0])]).detach().requires_grad_(True)
    p1 = float(detected(one, still(people))[0])
    p2 = float(detected(back_and_forth, still(people))[0])
    assert p2 == pytest.approx(1.0 - (1.0 - p1) ** 2, rel=0.02)


def test_the_searchers_hazard_counts_and_the_uav_gets_only_what_is_left() -> None:
    people = np.array([[200.0, 0.0], [200.0, 500.0]])
    cp = straight(0.0, 60.0)
    counts = chain_ops.sample_plan(cp.detach().numpy(), 5.0, 64)
    alone = plan_pos([cp], [counts], [8.0], still(people), DET)
    with_searchers = plan_pos([cp], [counts], [8.0], still(people, np.array([2.0, 2.0])), DET)
    p_uav = DET.pass_probability(60.0)
    p_s = 1.0 - np.exp(-2.0)
    assert float(alone.detach()) == pytest.approx(0.5 * p_uav, rel=0.02)
    expected = 0.5 * (1.0 - (1.0 - p_uav) * (1.0 - p_s)) + 0.5 * p_s
    assert float(with_searchers.detach()) == pytest.approx(expected, rel=0.02)


def test_a_moving_person_is_seen_where_they_are_when_the_uav_passes() -> None:
    # The person stands at x = 300 m until t = 20 s, then is 200 m north: a UAV at 8 m/s reaches x = 300 m at
    # t = 37.5 s and misses them; one flying the same line at y = 200 m sees them.
    times = np.array([0.0, 20.0, 21.0, 600.0])
    track = np.array([[300.0, 0.0], [300.0, 0.0], [300.0, 200.0], [300.0, 200.0]])
    particles = Particles(
        times, torch.tensor(track[:, None, :]), torch.ones(1, dtype=torch.float64), torch.zeros(1, dtype=torch.float64)
    )
    assert detected(straight(0.0, 60.0), particles)[0] < 0.01
    assert detected(straight(200.0, 60.0), particles)[0] == pytest.approx(DET.pass_probability(60.0), rel=0.02)


def test_the_gradient_moves_the_path_toward_unseen_people() -> None:
    half = 60.0 * DET.half_tan
    people = np.array([[200.0, 1.2 * half], [220.0, 1.3 * half]])
    cp = straight(0.0, 60.0)
    counts = chain_ops.sample_plan(cp.detach().numpy(), 5.0, 64)
    value = plan_pos([cp], [counts], [8.0], still(people), DET)
    value.backward()
    assert cp.grad is not None
    step = cp.detach().clone()
    step[1:-1, 1] += 5.0 * torch.sign(cp.grad[1:-1, 1])  # ascend in y, end points fixed
    assert float(cp.grad[:, 1].sum()) > 0
    assert float(plan_pos([step], [counts], [8.0], still(people), DET)) > float(value.detach())


def test_sweep_width_peaks_where_the_formula_says() -> None:
    h = np.linspace(10.0, 200.0, 2000)
    best = h[int(np.argmax(DET.sweep_width_m(h)))]
    assert best == pytest.approx(DET.uav_half_alt_m / np.sqrt(2.0 * np.log(2.0)), abs=0.2)


def test_particles_carry_the_searchers_hazard_on_their_own_tracks() -> None:
    # Two walkers: one on the searcher's line, one 100 m away; the searcher walks past both once.
    times = np.array([0.0, 100.0, 10000.0])
    positions = np.array([[[50.0, 0.0], [50.0, 100.0]]] * 3, dtype=np.float32)
    walkers = WalkerTracks(times, positions, "test")
    searcher = SearcherTrack(
        "s1", "A", np.array([0.0, 200.0]), np.array([[0.0, 0.0], [200.0, 0.0]]), np.zeros((0, 2)), True
    )
    det = DetectionModel(searcher_radius_m=10.0, searcher_p=0.5)
    particles = make_particles(walkers, 100.0, 1000.0, 2, (searcher,), det, np.random.default_rng(0))
    hazard = particles.searcher_hazard.numpy()
    assert hazard[0] == pytest.approx(-np.log(0.5), rel=0.05) and hazard[1] == 0.0
    assert float(pos(torch.zeros(2, dtype=torch.float64), particles)) == pytest.approx(0.25, rel=0.05)
