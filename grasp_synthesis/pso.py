"""Particle swarm optimisation (Kennedy and Eberhart; Sec. III.4.1.4) of a batch objective.

The objective takes the whole swarm (P, D) and returns (P,) energies, so one kernel call scores
every particle of a generation. Constriction-factor velocities (Clerc and Kennedy 2002), each
particle pulled to its own best and its group's best (one group by default: the swarm's best),
positions clipped to the bounds. Groups let one swarm carry particles of different kinds (the
grips of ``auto``) whose coordinates mean different things: a particle only follows its own kind.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

INERTIA, COGNITIVE, SOCIAL = 0.7298, 1.49618, 1.49618


class Swarm(NamedTuple):
    """The last generation: every particle's best position (P, D) and energy (P,)."""

    positions: np.ndarray
    energies: np.ndarray
    evaluations: int


def minimize(objective: Callable[[np.ndarray], np.ndarray], initial: np.ndarray,
             lower: np.ndarray, upper: np.ndarray, iterations: int,
             rng: np.random.Generator, groups: np.ndarray | None = None) -> Swarm:
    """Run the swarm from ``initial`` (P, D) for ``iterations`` generations.

    lower, upper : (D,) or per particle (P, D) bounds (equal bounds freeze a coordinate)
    groups       : (P,) int, each particle's group (its social attractor); None: one group
    """
    x = np.clip(np.array(initial, dtype=float), lower, upper)
    span = upper - lower
    v = rng.uniform(-0.1, 0.1, x.shape) * span
    energy = objective(x)
    best_x, best_e = x.copy(), energy.copy()
    groups = np.zeros(len(x), dtype=int) if groups is None else np.asarray(groups)
    members = [np.flatnonzero(groups == k) for k in np.unique(groups)]
    g = np.empty_like(x)
    for _ in range(iterations):
        for rows in members:
            g[rows] = best_x[rows[np.argmin(best_e[rows])]]
        r1, r2 = rng.random(x.shape), rng.random(x.shape)
        v = INERTIA * v + COGNITIVE * r1 * (best_x - x) + SOCIAL * r2 * (g - x)
        v = np.clip(v, -0.5 * span, 0.5 * span)
        x = np.clip(x + v, lower, upper)
        energy = objective(x)
        better = energy < best_e
        best_x[better], best_e[better] = x[better], energy[better]
    return Swarm(best_x, best_e, len(initial) * (iterations + 1))
