"""A joint path of straight segments whose corners are rounded by circular arcs (bounded deviation).

The planner returns a polyline in joint space whose segments were checked for collision. A time-optimal
parameterization needs a path with a curvature, not corners (at a corner the arm would have to stop),
so each interior waypoint is replaced by the circular arc tangent to its two segments whose distance
to the corner is at most ``max_deviation`` [rad] (and that uses at most half of either segment), as in
Kunz and Stilman's time-optimal trajectory generation. :class:`BlendedPath` is a TOPPRA geometric
path: ``path(s, order)`` for arc length ``s`` gives positions, tangents and curvature vectors.
"""

from __future__ import annotations

import numpy as np
from toppra.interpolator import AbstractGeometricPath

#: Corners turning by less than this [rad] are kept straight; a full reversal (pi) gets a tiny arc.
MIN_TURN = 1e-6


class BlendedPath(AbstractGeometricPath):
    """Straight segments through ``waypoints`` (M x n) with corners rounded to ``max_deviation`` [rad]."""

    def __init__(self, waypoints: np.ndarray, max_deviation: float):
        W = np.asarray(waypoints, dtype=float)
        keep = np.ones(len(W), bool)
        keep[1:] = np.linalg.norm(np.diff(W, axis=0), axis=1) > 1e-9
        W = W[keep]
        if len(W) < 2:
            W = np.vstack([W[:1], W[:1]])
        self._waypoints = W
        self._n = W.shape[1]
        # Pieces: kind 0 = line (p0, u), kind 1 = arc (centre c, x, y, radius r); each with a length.
        kinds, lengths, params, turns = [], [], [], []
        seg = np.diff(W, axis=0)
        L = np.linalg.norm(seg, axis=1)
        U = seg / np.maximum(L, 1e-12)[:, None]
        cut = np.zeros(len(W))  # arc length taken from both segments at each waypoint
        arcs = {}
        for j in range(1, len(W) - 1):
            u0, u1 = U[j - 1], U[j]
            c = float(np.clip(u0 @ u1, -1.0, 1.0))
            alpha = float(np.arccos(c))
            if alpha < MIN_TURN:
                continue
            half = min(alpha / 2.0, np.pi / 2.0 - 1e-6)
            r = max_deviation * np.cos(half) / max(1.0 - np.cos(half), 1e-12)
            ell = min(r * np.tan(half), 0.5 * L[j - 1], 0.5 * L[j])
            r = ell / np.tan(half)
            cut[j] = ell
            p1 = W[j] - ell * u0
            bis = u1 - u0
            centre = W[j] + bis / np.linalg.norm(bis) * (r / np.cos(half))
            x = (p1 - centre) / r
            arcs[j] = (centre, x, u0, r, alpha)
        for i in range(len(W) - 1):
            start = W[i] + cut[i] * U[i]
            length = L[i] - cut[i] - cut[i + 1]
            if length > 1e-12:
                kinds.append(0)
                lengths.append(length)
                params.append((start, U[i]))
                turns.append(0.0)
            if i + 1 in arcs:
                centre, x, y, r, alpha = arcs[i + 1]
                kinds.append(1)
                lengths.append(r * alpha)
                params.append((centre, x, y, r))
                turns.append(alpha)
        if not kinds:  # a zero-length path
            kinds, lengths, params, turns = [0], [0.0], [(W[0], np.zeros(self._n))], [0.0]
        self._kinds = np.array(kinds)
        self._turns = np.array(turns)
        self._lengths = np.array(lengths)
        self._starts = np.concatenate([[0.0], np.cumsum(self._lengths)])
        self._params = params
        self.length = float(self._starts[-1])

    # ------------------------------------------------------------------ toppra's interface
    @property
    def dof(self) -> int:
        return self._n

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([0.0, self.length])

    @property
    def waypoints(self):
        return self._starts, self._waypoints

    @property
    def breakpoints(self) -> np.ndarray:
        """Arc lengths where a piece ends (curvature jumps there)."""
        return self._starts.copy()

    def on_arc(self, s: np.ndarray) -> np.ndarray:
        """(N,) True where arc length ``s`` lies on a corner arc (off the planner's straight segments)."""
        piece = np.clip(np.searchsorted(self._starts, np.asarray(s, float), side="right") - 1, 0, len(self._kinds) - 1)
        return self._kinds[piece] == 1

    def arc_points(self, max_turn: float) -> np.ndarray:
        """Arc lengths inside the arcs, evenly spaced so the tangent turns at most ``max_turn`` [rad] between them."""
        out = []
        for k, (a, b) in enumerate(zip(self._starts[:-1], self._starts[1:])):
            if self._kinds[k] == 1:
                n = int(np.ceil(self._turns[k] / max_turn))
                if n > 1:
                    out.append(np.linspace(a, b, n + 1)[1:-1])
        return np.concatenate(out) if out else np.zeros(0)

    def __call__(self, path_positions, order: int = 0) -> np.ndarray:
        s = np.atleast_1d(np.asarray(path_positions, dtype=float))
        scalar = np.ndim(path_positions) == 0
        s = np.clip(s, 0.0, self.length)
        piece = np.clip(np.searchsorted(self._starts, s, side="right") - 1, 0, len(self._kinds) - 1)
        local = s - self._starts[piece]
        out = np.zeros((len(s), self._n))
        for k in np.unique(piece):
            m = piece == k
            d = local[m]
            if self._kinds[k] == 0:
                p0, u = self._params[k]
                if order == 0:
                    out[m] = p0 + d[:, None] * u
                elif order == 1:
                    out[m] = u
                # order 2 and more: zero on a line
            else:
                c, x, y, r = self._params[k]
                th = d / r
                cs, sn = np.cos(th)[:, None], np.sin(th)[:, None]
                if order == 0:
                    out[m] = c + r * (cs * x + sn * y)
                elif order == 1:
                    out[m] = -sn * x + cs * y
                elif order == 2:
                    out[m] = -(cs * x + sn * y) / r
                else:
                    out[m] = (sn * x - cs * y) / r**2
        return out[0] if scalar else out

    def max_deviation_from(self, waypoints: np.ndarray, samples_per_piece: int = 8) -> float:
        """Largest distance [rad] (max norm) between the path and the polyline (for tests)."""
        s = np.concatenate([np.linspace(a, b, samples_per_piece) for a, b in zip(self._starts[:-1], self._starts[1:])])
        pts = self(s)
        W = np.asarray(waypoints, float)
        best = np.full(len(pts), np.inf)
        for a, b in zip(W[:-1], W[1:]):
            ab = b - a
            t = np.clip((pts - a) @ ab / max(ab @ ab, 1e-12), 0.0, 1.0)
            best = np.minimum(best, np.max(np.abs(pts - (a + t[:, None] * ab)), axis=1))
        return float(best.max())


def reduce_waypoints(waypoints: np.ndarray, tolerance: float, return_index: bool = False) -> np.ndarray:
    """Drop waypoints the polyline passes within ``tolerance`` [rad] (max norm) of anyway (Ramer-Douglas-Peucker).

    A Cartesian line solved every few millimetres is nearly straight in joint space; its dozens of
    waypoints would each become a corner to round. The ends are always kept. ``return_index``: the
    indices of the kept waypoints instead.
    """
    W = np.asarray(waypoints, dtype=float)
    if len(W) <= 2:
        return np.arange(len(W)) if return_index else W
    keep = np.zeros(len(W), bool)
    keep[0] = keep[-1] = True
    stack = [(0, len(W) - 1)]
    while stack:
        i, k = stack.pop()
        if k <= i + 1:
            continue
        a, b = W[i], W[k]
        ab = b - a
        t = np.clip((W[i + 1:k] - a) @ ab / max(float(ab @ ab), 1e-18), 0.0, 1.0)
        d = np.max(np.abs(W[i + 1:k] - (a + t[:, None] * ab)), axis=1)
        j = int(np.argmax(d))
        if d[j] > tolerance:
            m = i + 1 + j
            keep[m] = True
            stack.extend([(i, m), (m, k)])
    return np.flatnonzero(keep) if return_index else W[keep]
