"""What every IK solver shares: the interface, the starts, the tool alternatives and the time budget.

:class:`IKSolver` is the interface (``solve(T_world_tcp, q_seed_full, rng, time_budget_s) -> IKResult``).
:class:`RestartingIK` implements it around one solver-specific step, :meth:`RestartingIK._descend`
(a local descent from one start toward one :class:`~planning.ik.targets.Goal`). Starts come in this
order: the caller's seed when its tool is already near the target (else after the first library seed),
the seed library's configurations nearest the target, then uniform random ones until the budget is
spent; from each start every tool alternative is tried (nearest first) before the next start. A
converged configuration counts only if ``is_valid`` accepts it (collision-free with the body, the
other arm where the seed has it, the table, bins and scene); one near a singularity (smallest
Jacobian singular value below ``min_conditioning``) or a joint limit (``min_limit_margin``) is kept as
a fallback while the search goes on, because straight tool lines from it would need wild joint
motions or stop at the limit.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from typing import Protocol

import numpy as np
import pinocchio as pin

from executive.config import IKConfig
from planning.ik.result import IKResult, IKStatus
from planning.ik.seeds import SeedLibrary
from planning.ik.targets import Goal, Symmetry, ToolTarget, as_target
from robot.model import RobotModel
from robot.transforms import rotation_angle
from robot.yumi.description import Arm

Validity = Callable[[np.ndarray], bool]
#: The caller's seed is tried first when its tool is this close to the target [m], [rad]; else the library's nearest is.
NEAR_SEED_DISTANCE = 0.05
#: Starts tried for a better-placed solution after one near a singularity or a joint limit was found.
FALLBACK_STARTS = 4
NEAR_SEED_ANGLE = 0.5
#: [s] wall-time ceiling of one local descent (:meth:`RestartingIK.track`): ``max_iterations`` bounds it,
#: ~2 ms at most on a 2-core machine; the ceiling is a safety net, not a budget
TRACK_CEILING_S = 0.1


def ik_settings(settings: IKConfig | None = None, **overrides) -> IKConfig:
    """``settings`` (default: the shipped ``planning.ik``) with single fields replaced; ``time_budget_s``
    [s] may stand for ``time_budget_ms``."""
    from dataclasses import replace

    from executive.config import load_config

    settings = settings or load_config().planning.ik
    if "time_budget_s" in overrides:
        overrides["time_budget_ms"] = 1000.0 * overrides.pop("time_budget_s")
    return replace(settings, **overrides) if overrides else settings


class IKSolver(Protocol):
    arm: Arm

    def solve(
        self,
        T_world_tcp: np.ndarray | ToolTarget,
        q_seed_full: np.ndarray,
        rng: np.random.Generator | None = None,
        time_budget_s: float | None = None,
    ) -> IKResult: ...


class RestartingIK:
    """IK for one arm with seeded restarts, tool alternatives and a time budget.

    Args:
        robot: the robot model.
        arm: ``left`` or ``right``.
        settings: ``planning.ik`` (tolerances, iterations, budget, library seeds).
        symmetry: the symmetry a plain 4x4 target gets (default: the arm's tool, see
            :func:`~planning.ik.targets.tool_symmetry`).
        library: the arm's seed library (None: caller's seed and random starts only).
        is_valid: check of a converged full configuration (None: accept every one).
    """

    name = "base"

    def __init__(
        self,
        robot: RobotModel,
        arm: Arm,
        settings: IKConfig,
        symmetry: Symmetry,
        library: SeedLibrary | None = None,
        is_valid: Validity | None = None,
    ):
        self.robot, self.arm, self.settings = robot, arm, settings
        self.symmetry = symmetry
        self.library = library
        self.is_valid = is_valid
        self.idx_q = robot.q_indices(arm)
        lim = robot.limits(arm)
        self.lower, self.upper = lim.lower.copy(), lim.upper.copy()
        self.tol_position, self.tol_rotation = settings.tol_position, settings.tol_rotation
        self.max_iterations = settings.max_iterations
        self.time_budget_s = settings.time_budget_ms / 1000.0
        from planning.ik.pinocchio_solver import reduced_arm_model

        jm = reduced_arm_model(robot, arm)
        self._jac_model = (jm, jm.createData())
        self._jac_frame = jm.getFrameId(robot.tcp_frame(arm))

    # ------------------------------------------------------------------ the solver-specific part
    def _descend(self, q_arm: np.ndarray, q_full: np.ndarray, goal: Goal, deadline: float) -> tuple[np.ndarray, float, float, int]:
        """Descend from ``q_arm`` toward ``goal``; returns (q_arm, position error [m], rotation error [rad], iterations)."""
        raise NotImplementedError

    def _tcp_pose(self, q_arm: np.ndarray, q_full: np.ndarray) -> np.ndarray:
        """``T_world_tcp`` at ``q_arm`` (to order the starts and the tool alternatives)."""
        raise NotImplementedError

    # ------------------------------------------------------------------ the shared driver
    def _starts(self, target: ToolTarget, q_seed_arm: np.ndarray, q_full: np.ndarray,
                rng: np.random.Generator) -> Iterator[tuple[str, np.ndarray]]:
        """The caller's seed first when its tool is near the target, then the library's nearest, then random."""
        seed = np.clip(q_seed_arm, self.lower, self.upper)
        library = []
        if self.library is not None and self.settings.library_seeds > 0:
            library = [self.library.q[i].copy() for i in
                       self.library.nearest(target.position, target.approach, self.settings.library_seeds)]
        T_seed = self._tcp_pose(seed, q_full)
        near = (np.linalg.norm(T_seed[:3, 3] - target.position) < NEAR_SEED_DISTANCE
                and float(T_seed[:3, 2] @ target.approach) > np.cos(NEAR_SEED_ANGLE))
        if near or not library:
            yield "seed", seed
            yield from (("library", q) for q in library)
        else:
            yield "library", library[0]
            yield "seed", seed
            yield from (("library", q) for q in library[1:])
        while True:
            yield "random", rng.uniform(self.lower, self.upper)

    def solve(
        self,
        T_world_tcp: np.ndarray | ToolTarget,
        q_seed_full: np.ndarray,
        rng: np.random.Generator | None = None,
        time_budget_s: float | None = None,
        is_valid: Validity | None | str = "default",
    ) -> IKResult:
        """Solve the tool pose for this arm; the rest of ``q_seed_full`` stays as it is (and is an obstacle).

        ``is_valid`` overrides the solver's validity check for this call (None: accept every solution).
        """
        check = self.is_valid if isinstance(is_valid, str) else is_valid
        t0 = time.perf_counter()
        budget = self.time_budget_s if time_budget_s is None else time_budget_s
        deadline = t0 + budget
        rng = rng if rng is not None else np.random.default_rng(0)
        target = as_target(T_world_tcp, self.symmetry)
        q_full = np.array(q_seed_full, dtype=float)
        if self.library is not None:
            beyond = self.library.out_of_reach(target.position)
            if beyond > 0.0:
                dist = beyond + self.library.reach
                return IKResult(IKStatus.OUT_OF_REACH, None, np.inf, np.inf, 0, 0, time.perf_counter() - t0,
                                f"target is {dist:.3f} m from the {self.arm} shoulder, beyond its {self.library.reach:.3f} m reach",
                                target.T_world_tcp)
        best: tuple[float, np.ndarray, float, float, np.ndarray] | None = None
        iterations = starts = invalid = 0
        fallback = None
        fallback_start = 0
        for kind, q0 in self._starts(target, q_full[self.idx_q], q_full, rng):
            goals = target.goals(self._tcp_pose(q0, q_full)[:3, :3]) if len(target.goals()) > 1 else target.goals()
            for goal in goals:
                q, pe, re, it = self._descend(q0.copy(), q_full, goal, deadline)
                iterations += it
                converged = pe < self.tol_position and re < self.tol_rotation
                if converged:
                    q_full[self.idx_q] = q
                    found = None
                    if check is None or check(q_full):
                        found = (q, pe, re)
                    else:
                        invalid += 1
                        repaired = self._repair(q.copy(), q_full, goal, deadline)
                        if repaired is not None:
                            q2, pe2, re2, it2 = repaired
                            iterations += it2
                            q_full[self.idx_q] = q2
                            if pe2 < self.tol_position and re2 < self.tol_rotation and (check is None or check(q_full)):
                                found = (q2, pe2, re2)
                    if found is not None:
                        if self.well_placed(found[0]):
                            return self._success(*found, iterations, starts, t0, goal, q_full)
                        if fallback is None:  # near a singularity or a limit: keep it, look on for a better one
                            fallback = (*found, goal)
                            fallback_start = starts
                cost = pe + 0.1 * re
                if best is None or cost < best[0]:
                    best = (cost, q.copy(), pe, re, goal.T_world_tcp)
                if time.perf_counter() > deadline:
                    break
            starts += 1
            if (self.settings.max_starts and starts >= self.settings.max_starts) or time.perf_counter() > deadline or (fallback is not None and starts - fallback_start > FALLBACK_STARTS):
                break
        if fallback is not None:
            q_full[self.idx_q] = fallback[0]
            return self._success(fallback[0], fallback[1], fallback[2], iterations, starts, t0, fallback[3], q_full)
        assert best is not None
        elapsed = time.perf_counter() - t0
        if invalid:
            return IKResult(IKStatus.COLLISION, best[1], best[2], best[3], iterations, starts, elapsed,
                            f"{invalid} converged solutions in {starts} starts were in collision", best[4])
        return IKResult(IKStatus.NO_SOLUTION, best[1], best[2], best[3], iterations, starts, elapsed,
                        f"no convergence in {starts} starts in {elapsed * 1000:.1f} ms "
                        f"(best error {best[2] * 1000:.1f} mm, {np.degrees(best[3]):.1f} deg)", best[4])

    def well_placed(self, q_arm: np.ndarray) -> bool:
        """Not near a singularity (``min_conditioning``) nor within ``min_limit_margin`` [rad] of a joint
        limit: from such a configuration the tool can move on in every direction (lines, lifts)."""
        margin = float(np.min(np.minimum(q_arm - self.lower, self.upper - q_arm)))
        return margin >= self.settings.min_limit_margin and self.conditioning(q_arm) >= self.settings.min_conditioning

    def conditioning(self, q_arm: np.ndarray) -> float:
        """Smallest singular value of the TCP Jacobian at ``q_arm`` (world-aligned; 0 at a singularity)."""
        model, data = self._jac_model
        J = pin.computeFrameJacobian(model, data, np.asarray(q_arm, float), self._jac_frame, pin.LOCAL_WORLD_ALIGNED)
        return float(np.linalg.svd(J, compute_uv=False)[-1])

    def track(self, T_world_tcp: np.ndarray, q_arm: np.ndarray, q_full: np.ndarray,
              time_budget_s: float = TRACK_CEILING_S) -> tuple[np.ndarray, bool]:
        """One local descent from ``q_arm`` to the exact pose (no restarts, no validity check): for
        following a tool line, where the solution must stay on the seed's branch. Returns (q, converged).
        ``max_iterations`` bounds it; ``time_budget_s`` [s] is a ceiling only."""
        q, pe, re, _ = self._descend(np.array(q_arm, dtype=float), np.asarray(q_full, float), Goal(np.asarray(T_world_tcp, float)),
                                     time.perf_counter() + time_budget_s)
        return q, bool(pe < self.tol_position and re < self.tol_rotation)

    def tcp_pose(self, q_arm: np.ndarray, q_full: np.ndarray) -> np.ndarray:
        """``T_world_tcp`` at the arm joints ``q_arm`` (rest of the robot from ``q_full``)."""
        return self._tcp_pose(np.asarray(q_arm, float), np.asarray(q_full, float))

    def _repair(self, q_arm: np.ndarray, q_full: np.ndarray, goal: Goal, deadline: float) -> tuple[np.ndarray, float, float, int] | None:
        """A second descent from a converged configuration that collides (None: the solver has none)."""
        return None

    def _success(self, q, pe, re, iterations, starts, t0, goal, q_full) -> IKResult:
        return IKResult(IKStatus.SUCCESS, q.copy(), pe, re, iterations, starts, time.perf_counter() - t0, "",
                        self._reached_pose(goal, q, q_full))

    def _reached_pose(self, goal: Goal, q_arm: np.ndarray, q_full: np.ndarray) -> np.ndarray:
        T = np.array(goal.T_world_tcp, dtype=float)
        if goal.free_yaw:
            T[:3, :3] = goal.rotation_for(self._tcp_pose(q_arm, q_full)[:3, :3])
        return T


def rotation_error(R_a: np.ndarray, R_b: np.ndarray) -> float:
    return rotation_angle(R_a.T @ R_b)
