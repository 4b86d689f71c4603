"""The LP feasibility test, Laplacian editing, PSO and the closing model's statistics."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_synthesis.editing import laplacian_edit
from grasp_synthesis.feasibility import feasibility, load_capacity
from grasp_synthesis.motion_model import fit_closing_model, resample, time_warp
from grasp_synthesis.pso import minimize

COM = np.zeros(3)


def test_an_antipodal_pinch_holds_and_adjacent_faces_do_not() -> None:
    opposite = feasibility([[-0.03, 0, 0], [0.03, 0, 0]], [[-1, 0, 0], [1, 0, 0]], COM, 0.1, 0.8)
    assert opposite.feasible
    assert opposite.normal_forces.sum() == pytest.approx(0.1 * 9.81 / 0.8, rel=0.02)
    adjacent = feasibility([[-0.03, 0, 0], [0, 0.03, 0]], [[-1, 0, 0], [0, 1, 0]], COM, 0.1, 0.8)
    assert not adjacent.feasible


def test_too_heavy_or_too_slippery_is_infeasible() -> None:
    points, normals = [[-0.03, 0, 0], [0.03, 0, 0]], [[-1, 0, 0], [1, 0, 0]]
    assert not feasibility(points, normals, COM, 3.0, 0.8).feasible   # > 2 x 15 N x mu
    assert not feasibility(points, normals, COM, 0.1, 0.01).feasible
    assert feasibility(points, normals, COM, 2.0, 0.8).feasible


def test_load_capacity_is_the_weight_multiple_at_the_feasibility_limit() -> None:
    points, normals = [[-0.03, 0, 0], [0.03, 0, 0]], [[-1, 0, 0], [1, 0, 0]]
    capacity = load_capacity(points, normals, COM, 0.1, 0.8)
    # each pad's pyramid has an edge along z: 2 pads x 15 N x mu carry the weight
    assert capacity == pytest.approx(2 * 15.0 * 0.8 / (0.1 * 9.81), rel=1e-6)
    assert feasibility(points, normals, COM, 0.1 * capacity * 0.99, 0.8).feasible
    assert not feasibility(points, normals, COM, 0.1 * capacity * 1.01, 0.8).feasible
    adjacent = [[-0.03, 0, 0], [0, 0.03, 0]], [[-1, 0, 0], [0, 1, 0]]
    assert load_capacity(*adjacent, COM, 0.1, 0.8) < 1.0


def test_laplacian_edit_meets_the_boundaries_and_keeps_the_detail() -> None:
    t = np.linspace(0, 1, 60)[:, None]
    example = np.hstack([np.sin(3 * t), t ** 2])
    start, end = example[0] + [0.2, -0.1], example[-1] + [0.3, 0.2]
    edited = laplacian_edit(example, start, end)
    np.testing.assert_allclose(edited[0], start, atol=0.02)
    np.testing.assert_allclose(edited[-1], end, atol=0.02)
    detail = np.diff(edited, 2, axis=0) - np.diff(example, 2, axis=0)
    assert np.abs(detail).max() < 0.01
    assert np.abs(edited - example).max() > 0.15


def test_pso_finds_the_minimum_of_a_bowl() -> None:
    rng = np.random.default_rng(0)
    target = np.array([0.5, -1.0, 2.0])
    swarm = minimize(lambda x: np.sum((x - target) ** 2, axis=1), rng.normal(size=(20, 3)),
                     np.full(3, -3.0), np.full(3, 3.0), 60, rng)
    np.testing.assert_allclose(swarm.positions[np.argmin(swarm.energies)], target, atol=1e-3)


def test_pso_groups_each_follow_their_own_best() -> None:
    # two kinds of particle in one swarm, each kind with its own bowl and a frozen coordinate
    rng = np.random.default_rng(1)
    groups = np.repeat([0, 1], 12)
    targets = np.where(groups[:, None] == 0, [0.5, -1.0, 0.0], [-2.0, 0.0, 1.5])
    lower = np.tile([-3.0, -3.0, -3.0], (24, 1))
    upper = np.tile([3.0, 3.0, 3.0], (24, 1))
    lower[groups == 0, 2] = upper[groups == 0, 2] = 0.0
    swarm = minimize(lambda x: np.sum((x - targets) ** 2, axis=1), rng.normal(size=(24, 3)),
                     lower, upper, 60, rng, groups=groups)
    for g in (0, 1):
        mine = np.flatnonzero(groups == g)
        best = swarm.positions[mine[np.argmin(swarm.energies[mine])]]
        np.testing.assert_allclose(best, targets[mine[0]], atol=1e-3)
    assert np.all(swarm.positions[groups == 0, 2] == 0.0)


def test_time_warp_recovers_a_known_warp() -> None:
    t = np.linspace(0, 1, 50)
    reference = np.stack([np.sin(np.pi * t), t], axis=1)
    source_times = np.linspace(0, 1, 70) ** 1.5
    segment = np.stack([np.sin(np.pi * source_times), source_times], axis=1)
    w = time_warp(reference, segment)
    assert np.all(np.diff(w) > 0) and w[0] == 0 and w[-1] == pytest.approx(69)
    assert np.abs(resample(segment, w) - reference).max() < 0.05


def test_closing_model_reproduces_its_sequences_and_samples_its_prior() -> None:
    rng = np.random.default_rng(1)
    base = np.linspace(0, 1, 40)[:, None] * rng.normal(size=(1, 33))
    segments = [base[np.round(np.linspace(0, 39, n)).astype(int)] * (1 + 0.1 * k)
                for k, n in enumerate(rng.integers(30, 50, 12))]
    model = fit_closing_model("tripod", segments, np.arange(3))
    assert model.n_alpha >= 1 and model.n_gamma >= 1
    z = model.sample(rng, 5)
    motion = model.motion(z[0, :model.n_alpha], z[0, model.n_alpha:])
    assert motion.shape[1] == 33 and 10 < len(motion) < 120
    assert np.all(np.isfinite(model.neg_log_prior(z)))
    centre, far = np.zeros((1, z.shape[1])), np.full((1, z.shape[1]), 3.0)
    assert model.neg_log_prior(centre)[0] < model.neg_log_prior(far)[0]
    from scipy.stats import multivariate_normal

    density = sum(w * multivariate_normal(mu, cov).pdf(z) for w, mu, cov in
                  zip(model.gmm_weights, model.gmm_means, model.gmm_covariances))
    np.testing.assert_allclose(model.neg_log_prior(z), -np.log(density), rtol=1e-9)


def _dense_reference(example, start, end, after_end, w1=10.0, w2=0.01):
    """Eq. III.17 stacked as one dense least-squares problem."""
    n = len(example)
    lap = np.zeros((n - 2, n))
    for i in range(n - 2):
        lap[i, i:i + 3] = (1.0, -2.0, 1.0)
    smooth = np.zeros((1, n))
    smooth[0, n - 2:] = (1.0, -2.0)
    a = np.vstack([lap, np.sqrt(w1) * np.eye(n)[[0, n - 1]], np.sqrt(w2) * smooth])
    b = np.vstack([lap @ example, np.sqrt(w1) * np.stack([start, end]),
                   -np.sqrt(w2) * after_end[None]])
    return np.linalg.lstsq(a, b, rcond=None)[0]


def test_banded_laplacian_edit_equals_the_dense_least_squares() -> None:
    rng = np.random.default_rng(2)
    example = np.cumsum(rng.normal(size=(40, 5)), axis=0)
    start, end, after = rng.normal(size=5), rng.normal(size=5), rng.normal(size=5)
    np.testing.assert_allclose(laplacian_edit(example, start, end, after),
                               _dense_reference(example, start, end, after), atol=1e-8)
