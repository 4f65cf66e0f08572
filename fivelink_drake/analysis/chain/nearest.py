"""The nearest mesh point of a state in the mesh's metric (eq. 13 / `analysis.mesh.metric`).

The mesh stores L (10 × 10, ``arrays["metric"]``) with distance d(x, p) = |L (x - p)| (x in
rad and rad/s); the nearest point is found with a k-d tree on the points' coordinates
z = P Lᵀ, so one look-up costs microseconds, not a scan of the mesh.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


class NearestPoint:
    """``near(X) -> (indices, distances)`` of the nearest points of `subset` (default: all)."""

    def __init__(self, mesh: dict, subset=None):
        self.L = np.asarray(mesh["metric"], float)
        self.index = np.arange(len(mesh["P"])) if subset is None else np.asarray(subset, int)
        self.tree = cKDTree(np.asarray(mesh["P"])[self.index] @ self.L.T) if len(self.index) else None

    def __call__(self, X):
        X = np.atleast_2d(np.asarray(X, float))
        if self.tree is None:
            return np.full(len(X), -1), np.full(len(X), np.inf)
        d, j = self.tree.query(X @ self.L.T)
        return self.index[j], d
