"""Inverse kinematics refinement of the grasp pose (end of Sec. III.4.1.4).

The optimiser leaves contact points near but not on the surface. Damped Gauss-Newton on the
33 DoF pulls each contact link of the grip onto the surface: its contact point is the link's
skin vertex nearest the object at each iteration (a pad touches where it is closest, so a
fixed vertex would fight the pad's tilt), its residual the signed distance minus
:data:`CONTACT_TARGET`. Every other hand vertex closer than :data:`CLEARANCE` to the object or
the table is pushed back out (one-sided residuals, weighted higher, so the fix never buys
contact with penetration), and a weak prior keeps the pose near the optimiser's.
Distances are read from the signed distance grid; ``exact`` (a callable giving exact signed
distances of points) polishes the last iterations on the active vertices.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .hand import HandGeometry

CONTACT_TARGET, CLEARANCE = 3e-4, 3e-4
_W_CONTACT, _W_CLEAR, _W_PRIOR, _DAMPING = 1.0, 10.0, 1e-4, 2e-4
#: largest change per iteration: palm position (m), any angle (rad); keeps the linearisation valid
_MAX_STEP_T, _MAX_STEP_R = 0.003, 0.06
_ACTIVE_BAND = 0.004  # vertices within this distance are checked by the exact polish (m)


def nearest_in_groups(distance: np.ndarray, groups: list[np.ndarray]) -> np.ndarray:
    """Per vertex group (a contact link's skin), the id of its vertex of least distance."""
    return np.array([g[np.argmin(distance[g])] for g in groups])


def refine_grasp(hand: HandGeometry, q0: np.ndarray, groups: list[np.ndarray], field,
                 exact: Callable[[np.ndarray], np.ndarray] | None = None, iterations: int = 14,
                 exact_iterations: int = 3) -> np.ndarray:
    """The grasp pose (33,) in the object frame after refinement (q0 in the object frame).

    groups : per contact link, the ids of its skin vertices
    """
    q = np.array(q0, dtype=float)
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
        contact_ids = nearest_in_groups(clear, groups)
        is_blocked = clear < CLEARANCE
        is_blocked[contact_ids] = False
        blocked = np.flatnonzero(is_blocked)
        ids = np.concatenate([contact_ids, blocked])
        residual = np.concatenate([_W_CONTACT * (clear[contact_ids] - CONTACT_TARGET),
                                   _W_CLEAR * (clear[blocked] - CLEARANCE)])
        weights = np.concatenate([np.full(len(contact_ids), _W_CONTACT),
                                  np.full(len(blocked), _W_CLEAR)])
        jac = subject.pose_jacobian(q, ids)                    # (k, 3, 33)
        rows = np.einsum("kc,kcd->kd", normal[ids], jac) * weights[:, None]
        # einsum, not BLAS: threaded BLAS on a 33 x 33 product only waits for busy cores
        lhs = np.einsum("ki,kj->ij", rows, rows) + (_W_PRIOR + _DAMPING) * np.eye(len(q))
        rhs = -np.einsum("ki,k->i", rows, residual) - _W_PRIOR * (q - q0)
        step = np.linalg.solve(lhs, rhs)
        scale = max(1.0, np.abs(step[:3]).max() / _MAX_STEP_T, np.abs(step[3:]).max() / _MAX_STEP_R)
        q = np.clip(q + step / scale, hand.lower, hand.upper)
    return q
