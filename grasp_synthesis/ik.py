"""Inverse kinematics refinement of the grasp pose (end of Sec. III.4.1.4).

The optimiser leaves contact points near but not on the surface. Damped Gauss-Newton on the
33 DoF pulls each contact point of the grip onto the surface (residual: its signed distance
minus :data:`CONTACT_TARGET`) while every other hand vertex closer than :data:`CLEARANCE` to
the object or the table is pushed back out (one-sided residuals, weighted higher, so the fix
never buys contact with penetration), and a weak prior keeps the pose near the optimiser's.
Distances are read from the signed distance grid; ``exact`` (a callable giving exact signed
distances of points) polishes the last iterations on the active vertices.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .hand import HandGeometry

CONTACT_TARGET, CLEARANCE = 2e-4, 6e-4
_W_CONTACT, _W_CLEAR, _W_PRIOR, _DAMPING = 1.0, 10.0, 2e-3, 1e-6
_ACTIVE_BAND = 0.004  # vertices within this distance are checked by the exact polish (m)


def refine_grasp(hand: HandGeometry, q0: np.ndarray, contact_ids: np.ndarray, field,
                 exact: Callable[[np.ndarray], np.ndarray] | None = None, iterations: int = 12,
                 exact_iterations: int = 3) -> np.ndarray:
    """The grasp pose (33,) in the object frame after refinement (q0 in the object frame)."""
    q = np.array(q0, dtype=float)
    contact_ids = np.asarray(contact_ids)
    others = np.setdiff1d(np.arange(hand.local.shape[0]), contact_ids)
    subject = hand.model.subject(None, None)
    for it in range(iterations + exact_iterations):
        vertices = subject.vertices(q)
        values = field.with_gradient(vertices)
        distance, gradient = values[:, 0].copy(), values[:, 1:]
        if exact is not None and it >= iterations:
            band = np.flatnonzero(distance < _ACTIVE_BAND)
            distance[band] = exact(vertices[band])
        table = vertices[:, 2]
        use_table = table < distance
        clear = np.where(use_table, table, distance)
        normal = np.where(use_table[:, None], np.array([0.0, 0.0, 1.0]), gradient)
        blocked = others[clear[others] < CLEARANCE]
        ids = np.concatenate([contact_ids, blocked])
        residual = np.concatenate([_W_CONTACT * (clear[contact_ids] - CONTACT_TARGET),
                                   _W_CLEAR * (clear[blocked] - CLEARANCE)])
        weights = np.concatenate([np.full(len(contact_ids), _W_CONTACT), np.full(len(blocked), _W_CLEAR)])
        jac = subject.pose_jacobian(q, ids)                    # (k, 3, 33)
        rows = np.einsum("kc,kcd->kd", normal[ids], jac) * weights[:, None]
        lhs = rows.T @ rows + (_W_PRIOR + _DAMPING) * np.eye(len(q))
        rhs = -rows.T @ residual - _W_PRIOR * (q - q0)
        q = np.clip(q + np.linalg.solve(lhs, rhs), hand.lower, hand.upper)
    return q
