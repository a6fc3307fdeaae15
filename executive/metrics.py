"""Mission metrics: ``summary.json`` computed from the event log alone.

SR = successful prehensile picks / prehensile attempts (pushes are not attempts);
CR = objects removed / objects in the scene (an object is removed once it has left the table: held,
fallen, or no part of its footprint over the clearing area, :func:`footprint_overlaps`);
MPPH (sim) = successful picks per hour of simulated time.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

#: Failure categories of ``summary.json``; "other" extends INTERFACES.md's four.
FAILURE_KINDS = ("ik", "plan", "slip", "seal", "other")


def mpph(successes: int, seconds: float) -> float:
    """Successful picks per hour [1/h] in ``seconds`` [s] of (sim, or sim + compute) time; 0 without time."""
    return round(successes / (seconds / 3600.0), 1) if seconds > 0 else 0.0

def failure_kind(stage: str, reason: str) -> str:
    """Map a failure event's stage and reason to a summary category."""
    if stage == "ik":
        return "ik"
    if stage in ("plan", "timing"):
        return "plan"
    if stage in ("verify", "carry"):
        return "seal" if "seal" in reason or "vacuum" in reason else "slip"
    return "other"


def footprint_overlaps(p_xy: np.ndarray, x_range: tuple[float, float], y_range: tuple[float, float]) -> bool:
    """Whether the convex hull of the points ``p_xy`` (N x 2) [m] overlaps the rectangle
    ``x_range`` x ``y_range`` [m] (edges touching count): no separating axis among the rectangle's two
    and the hull's edge normals."""
    from scipy.spatial import ConvexHull, QhullError

    p = np.asarray(p_xy, float)
    lo = np.array([x_range[0], y_range[0]])
    hi = np.array([x_range[1], y_range[1]])
    if np.any(p.max(axis=0) < lo) or np.any(p.min(axis=0) > hi):
        return False
    try:
        hull = p[ConvexHull(p).vertices]
    except QhullError:  # a footprint without area (a point, a segment): the bounding boxes overlap
        return True
    corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    edges = np.roll(hull, -1, axis=0) - hull
    for n in np.column_stack([-edges[:, 1], edges[:, 0]]):
        if not np.any(n):
            continue
        a, b = hull @ n, corners @ n
        if a.max() < b.min() or b.max() < a.min():
            return False
    return True


def summarize(events: list[dict]) -> dict:
    """The ``summary.json`` of a mission, from its events (the ``start`` and ``end`` events carry the
    scene facts: method, seed, object count, objects removed)."""
    start = next((e for e in events if e["event"] == "start"), None)
    end = next((e for e in reversed(events) if e["event"] == "end"), None)
    if start is None or end is None:
        raise ValueError("a mission log needs a 'start' and an 'end' event")
    attempts = [e for e in events if e["event"] == "attempt"]
    successes = sum(1 for e in attempts if e["success"])
    pushes = sum(1 for e in events if e["event"] == "push")
    failures = {k: 0 for k in FAILURE_KINDS}
    for e in events:
        if e["event"] == "failure":
            failures[failure_kind(e.get("stage", ""), e.get("reason", ""))] += 1
    objects, removed = int(start["objects"]), int(end["removed"])
    sim_time, wall_time = float(end["t_sim"]), float(end["t_wall"])
    return {
        "method": start["method"],
        "seed": int(start["seed"]),
        "objects": objects,
        "removed": removed,
        "attempts": len(attempts),
        "successes": successes,
        "pushes": pushes,
        "success_rate": round(successes / len(attempts), 3) if attempts else 0.0,
        "completion_rate": round(removed / objects, 3) if objects else 1.0,
        "sim_time_s": round(sim_time, 2),
        "wall_time_s": round(wall_time, 2),
        "mpph_sim": mpph(successes, sim_time),
        "failures": failures,
        # Extensions of INTERFACES.md's summary:
        "end_reason": end.get("reason", ""),
        "mean_sim_time_per_pick_s": round(sim_time / successes, 2) if successes else None,
        "pushes_to_grasp": sum(1 for e in attempts if e["success"] and e.get("after_push") and e["action"] == "grasp"),
        "pushes_to_suction": sum(1 for e in attempts if e["success"] and e.get("after_push") and e["action"] == "suction"),
        "picks_by_action": {a: sum(1 for e in attempts if e["success"] and e["action"] == a) for a in ("grasp", "suction")},
    }


def write_summary(summary: dict, path: str | Path) -> Path:
    path = Path(path)
    path.write_text(json.dumps(summary, indent=2) + "\n")
    return path
