"""Optimisable UAV paths: C1 cubic Bezier chains in ``[x_enu_m, y_enu_m, alt_agl_m]`` (torch).

Parametrisation (C1 and altitude limits hold by construction):

* joints ``J_0 .. J_n`` (``J_0``, ``J_n`` horizontally fixed at the start and end points) and tangents
  ``T_0 .. T_n``; segment ``k`` has control points ``[J_k, J_k + T_k, J_{k+1} - T_{k+1}, J_{k+1}]``, so the
  derivative is continuous at every joint;
* joint altitudes ``h_min + (h_max - h_min) sigmoid(a_k)``, and altitude tangents
  ``tanh(d_k) * min(J_k - h_min, h_max - J_k)``: every control point stays within ``[h_min, h_max]``, so by
  the convex-hull property the whole curve does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import NDArray

from planner.errors import require

Tensor = torch.Tensor
F64 = torch.float64
_GL_X, _GL_WEIGHT = np.polynomial.legendre.leggauss(8)  # 8 nodes per segment match dense quadrature to 1e-5
_GL_T = torch.tensor(0.5 * (_GL_X + 1.0), dtype=F64)
_GL_W = torch.tensor(0.5 * _GL_WEIGHT, dtype=F64)


def _bernstein(t: Tensor) -> Tensor:
    s = 1.0 - t
    return torch.stack([s**3, 3 * s * s * t, 3 * s * t * t, t**3], dim=-1)


def _bernstein_derivative(t: Tensor) -> Tensor:
    s = 1.0 - t
    return torch.stack([-3 * s * s, 3 * s * s - 6 * s * t, 6 * s * t - 3 * t * t, 3 * t * t], dim=-1)


@dataclass
class ChainVariables:
    """The free parameters of one path, as leaf tensors for the optimiser."""

    joints_xy: Tensor  # (n - 1, 2) interior joints
    tangents_xy: Tensor  # (n + 1, 2)
    alt_raw: Tensor  # (n + 1,)
    alt_tangent_raw: Tensor  # (n + 1,)

    def parameters(self) -> list[Tensor]:
        return [self.joints_xy, self.tangents_xy, self.alt_raw, self.alt_tangent_raw]


class Chain:
    """One UAV's path between fixed horizontal end points, altitude within ``[h_min, h_max]`` AGL."""

    def __init__(self, start_xy: NDArray[np.float64], end_xy: NDArray[np.float64], h_min: float, h_max: float):
        require(h_max > h_min, "uav.alt_max_agl_m", "must exceed alt_min_agl_m")
        self.start = torch.tensor(np.asarray(start_xy, dtype=np.float64))
        self.end = torch.tensor(np.asarray(end_xy, dtype=np.float64))
        self.h_min, self.h_max = float(h_min), float(h_max)

    def variables_from_control_points(self, control_points: NDArray[np.float64]) -> ChainVariables:
        """Leaf tensors reproducing a C1 control polygon ``(3n + 1, 3)`` (altitudes clipped into range)."""
        cp = np.asarray(control_points, dtype=np.float64)
        joints = cp[0::3]
        tangents = np.empty((len(joints), 3))
        tangents[:-1] = cp[1::3] - joints[:-1]
        tangents[-1] = joints[-1] - cp[-2]
        span = self.h_max - self.h_min
        frac = np.clip((joints[:, 2] - self.h_min) / span, 1e-4, 1 - 1e-4)
        room = np.maximum(np.minimum(joints[:, 2] - self.h_min, self.h_max - joints[:, 2]), 1e-6)
        alt_t = np.clip(tangents[:, 2] / room, -0.999, 0.999)
        return ChainVariables(
            torch.tensor(joints[1:-1, :2].copy(), requires_grad=True),
            torch.tensor(tangents[:, :2].copy(), requires_grad=True),
            torch.tensor(np.log(frac / (1 - frac)), requires_grad=True),
            torch.tensor(np.arctanh(alt_t), requires_grad=True),
        )

    def control_points(self, v: ChainVariables) -> Tensor:
        """``(3n + 1, 3)`` control polygon from the variables (differentiable)."""
        joints_xy = torch.cat([self.start[None], v.joints_xy, self.end[None]], dim=0)
        alt = self.h_min + (self.h_max - self.h_min) * torch.sigmoid(v.alt_raw)
        room = torch.minimum(alt - self.h_min, self.h_max - alt)
        alt_t = torch.tanh(v.alt_tangent_raw) * room
        joints = torch.cat([joints_xy, alt[:, None]], dim=1)
        tangents = torch.cat([v.tangents_xy, alt_t[:, None]], dim=1)
        p1 = joints[:-1] + tangents[:-1]
        p2 = joints[1:] - tangents[1:]
        seg = torch.stack([joints[:-1], p1, p2, joints[1:]], dim=1)  # (n, 4, 3)
        return torch.cat([seg[:, :3].reshape(-1, 3), joints[-1:]], dim=0)


def segments(control_points: Tensor) -> Tensor:
    """``(n, 4, 3)`` per-segment control points."""
    n = (control_points.shape[0] - 1) // 3
    idx = 3 * torch.arange(n)[:, None] + torch.arange(4)[None, :]
    return control_points[idx]


def sample_plan(control_points: NDArray[np.float64], spacing_m: float, max_per_segment: int = 16) -> Tensor:
    """Per-segment sample counts for a path: about one sample every ``spacing_m`` of the initial segment
    length (at least 2 per segment). Fixed for an optimisation run, so the objective stays smooth."""
    cp = np.asarray(control_points)
    n = (len(cp) - 1) // 3
    lengths = [float(np.linalg.norm(np.diff(cp[3 * k : 3 * k + 4, :2], axis=0), axis=1).sum()) for k in range(n)]
    counts = [int(np.clip(np.ceil(length / spacing_m), 2, max_per_segment)) for length in lengths]
    return torch.tensor(counts)


def sample(control_points: Tensor, counts: Tensor) -> tuple[Tensor, Tensor]:
    """Points at the midpoints of ``counts[k]`` equal parameter steps of each segment ``k``, and the
    horizontal path length each stands for. Returns ``(points (M, 3), ds_m (M,))``, ``M = sum(counts)``."""
    seg = segments(control_points)
    k = torch.repeat_interleave(torch.arange(len(counts)), counts)
    start = torch.cumsum(counts, 0) - counts
    j = torch.arange(int(counts.sum())) - start[k]
    c = counts[k].to(F64)
    t = (j.to(F64) + 0.5) / c
    s = seg[k]
    pts = torch.einsum("mi,mid->md", _bernstein(t), s)
    d = torch.einsum("mi,mid->md", _bernstein_derivative(t), s)
    ds = torch.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2 + 1e-9) / c
    return pts, ds


def tangent_xy(control_points: Tensor, counts: Tensor) -> Tensor:
    """``(M, 2)`` unit horizontal direction of travel at the same points as :func:`sample`."""
    seg = segments(control_points)
    k = torch.repeat_interleave(torch.arange(len(counts)), counts)
    start = torch.cumsum(counts, 0) - counts
    c = counts[k].to(F64)
    t = ((torch.arange(int(counts.sum())) - start[k]).to(F64) + 0.5) / c
    d = torch.einsum("mi,mid->md", _bernstein_derivative(t), seg[k][..., :2])
    return d / torch.sqrt(torch.sum(d * d, dim=-1, keepdim=True) + 1e-12)


def _bernstein_second(t: Tensor) -> Tensor:
    s = 1.0 - t
    return torch.stack([6 * s, -12 * s + 6 * t, 6 * s - 12 * t, 6 * t], dim=-1)


def curvature(control_points: Tensor, counts: Tensor) -> Tensor:
    """Horizontal curvature ``|x' y'' - y' x''| / |v|^3`` (1/m) at the same points as :func:`sample`."""
    seg = segments(control_points)
    k = torch.repeat_interleave(torch.arange(len(counts)), counts)
    start = torch.cumsum(counts, 0) - counts
    c = counts[k].to(F64)
    t = ((torch.arange(int(counts.sum())) - start[k]).to(F64) + 0.5) / c
    s = seg[k][..., :2]
    d1 = torch.einsum("mi,mid->md", _bernstein_derivative(t), s)
    d2 = torch.einsum("mi,mid->md", _bernstein_second(t), s)
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    speed = torch.sqrt(torch.sum(d1 * d1, dim=-1) + 1e-9)
    return torch.abs(cross) / speed**3


def arc_length(control_points: Tensor) -> Tensor:
    """Arc length in ``(x, y, agl)`` space (8-node Gauss-Legendre per segment), metres."""
    seg = segments(control_points)
    d = torch.einsum("ti,kid->ktd", _bernstein_derivative(_GL_T), seg)
    speed = torch.sqrt(torch.sum(d * d, dim=-1) + 1e-9)
    return torch.sum(speed * _GL_W)


def bending_energy(control_points: Tensor) -> Tensor:
    """``sum_k 12 (|a|^2 + a.c + |c|^2)`` with ``a = P0 - 2P1 + P2``, ``c = P1 - 2P2 + P3`` (m^2)."""
    seg = segments(control_points)
    a = seg[:, 0] - 2 * seg[:, 1] + seg[:, 2]
    c = seg[:, 1] - 2 * seg[:, 2] + seg[:, 3]
    return 12.0 * torch.sum(a * a + a * c + c * c)
