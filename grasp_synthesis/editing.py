"""Laplacian motion editing (Eq. III.17) and the nearest-example search that feeds it.

Given an example motion q~ (N, d), find q (N, d) keeping q~'s second differences (its 1-D
Laplacian coordinates, the motion's detail) while meeting boundary poses C1 and CN (weight w1)
and, when the next pose q_{N+1} is known, keeping the velocity through the last frame smooth
(weight w2). Every column of q shares one (N, N) normal matrix, solved once for all d columns.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve

W1, W2 = 10.0, 0.01


def laplacian_edit(example: np.ndarray, start: np.ndarray, end: np.ndarray,
                   after_end: np.ndarray | None = None, w1: float = W1, w2: float = W2) -> np.ndarray:
    """Edited motion (N, d) from ``example`` (N, d) with q_1 ~ start and q_N ~ end (Eq. III.17)."""
    example = np.asarray(example, dtype=float)
    n = len(example)
    if n < 3:
        raise ValueError(f"an example needs at least 3 frames, got {n}")
    lap = np.zeros((n - 2, n))
    idx = np.arange(n - 2)
    lap[idx, idx], lap[idx, idx + 1], lap[idx, idx + 2] = 1.0, -2.0, 1.0
    rows = [lap, np.sqrt(w1) * np.eye(n)[[0]], np.sqrt(w1) * np.eye(n)[[n - 1]]]
    targets = [lap @ example, np.sqrt(w1) * start[None], np.sqrt(w1) * end[None]]
    if after_end is not None:  # w2 ||q_{N+1} + q_{N-1} - 2 q_N||^2, q_{N+1} known
        smooth = np.zeros((1, n))
        smooth[0, n - 2], smooth[0, n - 1] = 1.0, -2.0
        rows.append(np.sqrt(w2) * smooth)
        targets.append(-np.sqrt(w2) * np.asarray(after_end, dtype=float)[None])
    a, b = np.vstack(rows), np.vstack(targets)
    return solve(a.T @ a, a.T @ b, assume_a="pos")


def nearest_example(features: np.ndarray, query: np.ndarray) -> int:
    """Index of the row of features (n, k) nearest the query (k,)."""
    return int(np.argmin(np.sum((features - query) ** 2, axis=1)))
