"""Straight tool lines: approach, lift and push strokes as IK along the line with continuity checks.

:func:`tool_line` places waypoints every ``planning.cartesian.step`` metres on the straight line between
two tool poses (orientation interpolated), solves each by a local IK descent seeded with the previous
solution, and fails when a waypoint does not converge or the joints jump by more than
``max_joint_step`` between neighbours (the arm would leave the line, e.g. through a branch switch).
:func:`check_line` then tests the joint segments between waypoints for collision, with the checker
that applies at each distance along the line (e.g. the target's neighbourhood allowed near the end).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from planning.collision_world import ArmChecker
from planning.ik.solver import RestartingIK
from robot.transforms import rotation_angle


@dataclass(frozen=True)
class LineResult:
    """Joint waypoints (M x 7) of a tool line, and the distance [m] of each waypoint from the line's start."""

    success: bool
    waypoints: np.ndarray | None = field(repr=False)
    distances: np.ndarray | None = field(repr=False)
    reason: str = ""
    length: float = 0.0  # [m]
    time_s: float = 0.0


def line_poses(T_start: np.ndarray, T_end: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Poses every ``step`` [m] (at least one interval) from ``T_start`` to ``T_end``, and their distances."""
    p0, p1 = T_start[:3, 3], T_end[:3, 3]
    length = float(np.linalg.norm(p1 - p0))
    turn = rotation_angle(T_start[:3, :3].T @ T_end[:3, :3])
    n = max(1, int(np.ceil(length / step)), int(np.ceil(turn / 0.05)))
    s = np.linspace(0.0, 1.0, n + 1)
    T = np.repeat(np.asarray(T_start, float)[None], n + 1, axis=0)
    T[:, :3, 3] = p0 + s[:, None] * (p1 - p0)
    if turn > 1e-9:
        slerp = Slerp([0.0, 1.0], Rotation.from_matrix([T_start[:3, :3], T_end[:3, :3]]))
        T[:, :3, :3] = slerp(s).as_matrix()
    return T, s * length


def tool_line(ik: RestartingIK, q_full: np.ndarray, T_end: np.ndarray, step: float, max_joint_step: float,
              time_budget_s: float = 0.05) -> LineResult:
    """IK along the straight line from the tool pose at ``q_full`` to ``T_end`` (exact pose, world)."""
    t0 = time.perf_counter()
    q_full = np.asarray(q_full, float)
    q = q_full[ik.idx_q].copy()
    T_start = ik.tcp_pose(q, q_full)
    poses, dist = line_poses(T_start, np.asarray(T_end, float), step)
    deadline = t0 + time_budget_s
    out = [q]
    for k in range(1, len(poses)):
        q_next, ok = ik.track(poses[k], q, q_full, max(deadline - time.perf_counter(), 1e-4))
        if not ok:
            return LineResult(False, None, None, f"IK lost the line {dist[k]:.3f} m along it", dist[-1], time.perf_counter() - t0)
        jump = float(np.max(np.abs(q_next - q)))
        if jump > max_joint_step:
            return LineResult(False, None, None, f"joints jump {jump:.2f} rad {dist[k]:.3f} m along the line "
                              f"(more than {max_joint_step:.2f})", dist[-1], time.perf_counter() - t0)
        out.append(q_next)
        q = q_next
        if time.perf_counter() > deadline:
            return LineResult(False, None, None, f"line IK over its {time_budget_s * 1000:.0f} ms budget", dist[-1],
                              time.perf_counter() - t0)
    return LineResult(True, np.array(out), dist, "", float(dist[-1]), time.perf_counter() - t0)


def check_line(q_base: np.ndarray, waypoints: np.ndarray, distances: np.ndarray,
               checker_at: Callable[[float], ArmChecker], resolution: float) -> str:
    """'' when every joint segment between waypoints is free with the checker for its distance along the line,
    else the reason. ``checker_at(d)`` gives the checker for a segment ending ``d`` [m] from the line's start."""
    for k in range(len(waypoints)):
        checker = checker_at(float(distances[k]))
        if not checker.arm_state_valid(q_base, waypoints[k]):
            return f"line in collision {distances[k]:.3f} m along it"
        if k > 0 and not checker.segment_valid(q_base, waypoints[k - 1], waypoints[k], resolution):
            return f"line in collision between {distances[k - 1]:.3f} and {distances[k]:.3f} m along it"
    return ""
