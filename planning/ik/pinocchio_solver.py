"""Damped-least-squares IK on the Pinocchio model, with joint limits and seeded random restarts."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from planning.ik.result import IKResult, IKStatus
from robot.model import RobotModel
from robot.yumi.description import Arm


class PinocchioIK:
    """Solve ``T_world_tcp`` for one arm; the other joints of the seed configuration stay fixed.

    Args:
        robot: the Pinocchio robot model.
        arm: ``left`` or ``right``.
        frame: the frame to place (default: the arm's TCP).
        tol_position: convergence tolerance [m].
        tol_rotation: convergence tolerance [rad].
        damping: Levenberg-Marquardt damping [-] added to J J^T.
        max_step: largest joint step per iteration [rad].
        max_iterations: iterations per restart.
        time_budget_s: wall-clock budget over all restarts [s].
        is_valid: optional check of a converged full configuration (e.g. collision-free).
    """

    def __init__(
        self,
        robot: RobotModel,
        arm: Arm,
        frame: str | None = None,
        tol_position: float = 1e-4,
        tol_rotation: float = 1e-3,
        damping: float = 1e-4,
        max_step: float = 0.4,
        max_iterations: int = 60,
        time_budget_s: float = 0.02,
        is_valid: Callable[[np.ndarray], bool] | None = None,
    ):
        self.robot = robot
        self.arm = arm
        self.frame_id = robot.frame_id(frame or robot.tcp_frame(arm))
        self.idx_q = robot.q_indices(arm)
        self.idx_v = robot.v_indices(arm)
        lim = robot.limits(arm)
        self.lower, self.upper = lim.lower, lim.upper
        self.tol_position, self.tol_rotation = tol_position, tol_rotation
        self.damping, self.max_step = damping, max_step
        self.max_iterations, self.time_budget_s = max_iterations, time_budget_s
        self.is_valid = is_valid
        self._data = robot.model.createData()

    def _descend(self, q: np.ndarray, target: pin.SE3, deadline: float) -> tuple[np.ndarray, float, float, int]:
        model, data, fid = self.robot.model, self._data, self.frame_id
        eye6 = np.eye(6)
        pos_err = rot_err = np.inf
        for it in range(1, self.max_iterations + 1):
            pin.forwardKinematics(model, data, q)
            oMf = pin.updateFramePlacement(model, data, fid)
            dM = target.actInv(oMf)
            err = pin.log6(dM).vector
            pos_err, rot_err = float(np.linalg.norm(dM.translation)), float(np.linalg.norm(err[3:]))
            if pos_err < self.tol_position and rot_err < self.tol_rotation:
                return q, pos_err, rot_err, it
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)[:, self.idx_v]
            J = pin.Jlog6(dM) @ J
            dq = -J.T @ np.linalg.solve(J @ J.T + self.damping * eye6, err)
            step = np.max(np.abs(dq))
            if step > self.max_step:
                dq *= self.max_step / step
            q[self.idx_q] = np.clip(q[self.idx_q] + dq, self.lower, self.upper)
            if time.perf_counter() > deadline:
                break
        return q, pos_err, rot_err, self.max_iterations

    def solve(
        self,
        T_world_tcp: np.ndarray,
        q_seed: np.ndarray,
        rng: np.random.Generator | None = None,
        time_budget_s: float | None = None,
    ) -> IKResult:
        """IK from the full seed configuration, then from random restarts until the budget is spent."""
        t0 = time.perf_counter()
        deadline = t0 + (self.time_budget_s if time_budget_s is None else time_budget_s)
        rng = rng if rng is not None else np.random.default_rng(0)
        target = pin.SE3(np.asarray(T_world_tcp, dtype=float))
        base = np.array(q_seed, dtype=float)
        best: tuple[float, np.ndarray, float, float] | None = None
        iterations = restarts = 0
        invalid = 0
        q = base.copy()
        q[self.idx_q] = np.clip(q[self.idx_q], self.lower, self.upper)
        while True:
            q, pe, re, it = self._descend(q, target, deadline)
            iterations += it
            converged = pe < self.tol_position and re < self.tol_rotation
            if converged and (self.is_valid is None or self.is_valid(q)):
                return IKResult(IKStatus.SUCCESS, q[self.idx_q].copy(), pe, re, iterations, restarts,
                                time.perf_counter() - t0)
            if converged:
                invalid += 1
            cost = pe + 0.1 * re
            if best is None or cost < best[0]:
                best = (cost, q[self.idx_q].copy(), pe, re)
            if time.perf_counter() > deadline:
                break
            restarts += 1
            q = base.copy()
            q[self.idx_q] = rng.uniform(self.lower, self.upper)
        status = IKStatus.COLLISION if invalid else IKStatus.NO_SOLUTION
        reason = (f"{invalid} converged solutions were invalid (collision)" if invalid
                  else f"no convergence in {restarts + 1} starts (best error {best[2] * 1000:.1f} mm, {np.degrees(best[3]):.1f} deg)")
        return IKResult(status, best[1], best[2], best[3], iterations, restarts, time.perf_counter() - t0, reason)
