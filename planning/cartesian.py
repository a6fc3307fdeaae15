"""Straight tool lines: approach, lift and push strokes as IK along the line with continuity checks.

:func:`tool_line` places waypoints every ``planning.cartesian.step`` metres on the straight line between
two tool poses (orientation interpolated), solves each by a local IK descent seeded with the previous
solution, halves a step whose joint motion strays from the line or exceeds ``max_joint_step``, and
fails when even a half-millimetre step does not converge or jumps (the arm would leave the line,
e.g. through a branch switch). Its budget is a count of local descents (``LINE_TRACKS_PER_STEP`` per
waypoint), so a line succeeds or fails alike on an idle or a busy machine.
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

#: Largest distance [m] between the line and the tool halfway between two waypoints.
LINE_TOLERANCE = 0.002
#: Smallest step [m] a line is split into before the IK counts as lost.
MIN_STEP = 0.0005
#: Local IK descents a line may spend per waypoint of its nominal spacing (a line takes 1.0-2.5; each
#: halved step costs one more), plus ``LINE_TRACKS_EXTRA`` for short lines.
LINE_TRACKS_PER_STEP = 8
LINE_TRACKS_EXTRA = 16


@dataclass(frozen=True)
class LineResult:
    """Joint waypoints (M x 7) of a tool line, and the distance [m] of each waypoint from the line's start."""

    success: bool
    waypoints: np.ndarray | None = field(repr=False)
    distances: np.ndarray | None = field(repr=False)
    reason: str = ""
    length: float = 0.0  # [m]
    time_s: float = 0.0  # [s] wall time
    tracks: int = 0  # local IK descents spent
    followed: float = 0.0  # [m] how far from the start the IK followed the line (its length on success)


def _pose_at(T_start: np.ndarray, T_end: np.ndarray, s: float, slerp) -> np.ndarray:
    T = np.array(T_start, dtype=float)
    T[:3, 3] = (1 - s) * T_start[:3, 3] + s * T_end[:3, 3]
    if slerp is not None:
        T[:3, :3] = slerp([s]).as_matrix()[0]
    return T


def tool_line(ik: RestartingIK, q_full: np.ndarray, T_end: np.ndarray, step: float, max_joint_step: float,
              tolerance: float = LINE_TOLERANCE, min_step: float = MIN_STEP) -> LineResult:
    """IK along the straight line from the tool pose at ``q_full`` to ``T_end`` (exact pose, world).

    Waypoints every ``step`` [m]; where the joint segment between two of them strays more than
    ``tolerance`` [m] from the line at its middle, or the joints move more than ``max_joint_step``
    [rad], the step is halved (down to ``min_step``), so the arm may speed through a near-singular
    stretch but never jumps between IK branches. At most ``LINE_TRACKS_PER_STEP`` local descents per
    waypoint (plus ``LINE_TRACKS_EXTRA``) are spent.
    """
    t0 = time.perf_counter()
    q_full = np.asarray(q_full, float)
    q = q_full[ik.idx_q].copy()
    T_start = ik.tcp_pose(q, q_full)
    T_end = np.asarray(T_end, float)
    length = float(np.linalg.norm(T_end[:3, 3] - T_start[:3, 3]))
    turn = rotation_angle(T_start[:3, :3].T @ T_end[:3, :3])
    slerp = Slerp([0.0, 1.0], Rotation.from_matrix([T_start[:3, :3], T_end[:3, :3]])) if turn > 1e-9 else None
    n = max(1, int(np.ceil(length / step)), int(np.ceil(turn / 0.05)))
    ds_min = min_step / max(length, 1e-9)
    budget = LINE_TRACKS_PER_STEP * n + LINE_TRACKS_EXTRA
    tracks = 0
    out, params = [q], [0.0]
    s_done = 0.0
    pending = [k / n for k in range(n, 0, -1)]  # a stack: next target parameter on top
    while pending:
        if tracks >= budget:
            return LineResult(False, None, None, f"line IK over its budget of {budget} descents "
                              f"{s_done * length:.3f} m along it", length, time.perf_counter() - t0, tracks,
                              s_done * length)
        s_next = pending[-1]
        q_next, ok = ik.track(_pose_at(T_start, T_end, s_next, slerp), q, q_full)
        tracks += 1
        good = ok and float(np.max(np.abs(q_next - q))) <= max_joint_step
        if good and length > 0:
            mid = ik.tcp_pose(0.5 * (q + q_next), q_full)[:3, 3]
            good = float(np.linalg.norm(mid - _pose_at(T_start, T_end, 0.5 * (s_done + s_next), None)[:3, 3])) <= tolerance
        if good:
            out.append(q_next)
            params.append(s_next)
            q, s_done = q_next, s_next
            pending.pop()
            continue
        if s_next - s_done <= ds_min:
            at = s_next * length
            if not ok:
                return LineResult(False, None, None, f"IK lost the line {at:.3f} m along it", length,
                                  time.perf_counter() - t0, tracks, s_done * length)
            jump = float(np.max(np.abs(q_next - q)))
            return LineResult(False, None, None, f"joints jump {jump:.2f} rad {at:.3f} m along the line "
                              f"(the arm would leave it)", length, time.perf_counter() - t0, tracks, s_done * length)
        pending.append(0.5 * (s_done + s_next))
    return LineResult(True, np.array(out), np.array(params) * length, "", length, time.perf_counter() - t0, tracks, length)


def check_line(q_base: np.ndarray, waypoints: np.ndarray, distances: np.ndarray,
               checker_at: Callable[[float], ArmChecker], resolution: float) -> str:
    """'' when every joint segment between waypoints is free with the checker for its distance along the line,
    else the reason. ``checker_at(d)`` gives the checker for a segment ending ``d`` [m] from the line's start."""
    return first_blocked(q_base, waypoints, distances, checker_at, resolution)[1]


def first_blocked(q_base: np.ndarray, waypoints: np.ndarray, distances: np.ndarray,
                  checker_at: Callable[[float], ArmChecker], resolution: float) -> tuple[int, str]:
    """(index of the first waypoint that is in collision or that the segment to it is, the reason), or
    (-1, '') when the whole line is free (see :func:`check_line`)."""
    for k in range(len(waypoints)):
        checker = checker_at(float(distances[k]))
        if not checker.arm_state_valid(q_base, waypoints[k]):
            return k, f"line in collision {distances[k]:.3f} m along it"
        if k > 0 and not checker.segment_valid(q_base, waypoints[k - 1], waypoints[k], resolution):
            return k, f"line in collision between {distances[k - 1]:.3f} and {distances[k]:.3f} m along it"
    return -1, ""
