"""Levenberg-Marquardt IK on a Pinocchio model reduced to one arm, with joint limits.

Each iteration is three Pinocchio calls (forward kinematics, frame Jacobian, SE(3) log and its
Jacobian) and one 6x6 solve on a 7-joint model: about 10-20 us in Python. The damping grows with the
squared error (Sugihara's rule), so far from the target steps are short and near it convergence is
quadratic; a start that stops improving is abandoned early so the budget goes to the next start.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv

from executive.config import IKConfig
from planning.ik.seeds import SeedLibrary
from planning.ik.solver import RestartingIK, Validity, ik_settings
from planning.ik.targets import Goal, Symmetry
from robot.model import RobotModel
from robot.yumi.description import Arm

#: Every this many iterations a start must have cut its error by :data:`PROGRESS_FACTOR`, or it is dropped.
PROGRESS_WINDOW = 12
PROGRESS_FACTOR = 0.5
#: Adaptive Levenberg-Marquardt: the damping shrinks by LAMBDA_DOWN after a good step, grows by
#: LAMBDA_UP after a refused one; past LAMBDA_MAX the start is stuck.
LAMBDA_DOWN = 0.3
LAMBDA_UP = 5.0
LAMBDA_MAX = 1e3


def reduced_arm_model(robot: RobotModel, arm: Arm) -> pin.Model:
    """The robot with every joint but the arm's 7 locked (at neutral; they do not move its TCP)."""
    keep = {robot.model.getJointId(n) for n in robot.desc.arm_joints[arm]}
    lock = [j for j in range(1, robot.model.njoints) if j not in keep]
    model = pin.buildReducedModel(robot.model, lock, robot.neutral())
    names = [model.names[j] for j in range(1, model.njoints)]
    if names != list(robot.desc.arm_joints[arm]):
        raise RuntimeError(f"reduced model joints {names} are not the arm's kinematic order")
    return model


def _dls_step(J: np.ndarray, err: np.ndarray, lam: float, max_step: float) -> np.ndarray:
    """The damped least-squares joint step J^T (J J^T + lam I)^-1 err [rad], scaled so no joint moves
    more than ``max_step`` [rad]."""
    H = J @ J.T
    H.flat[:: H.shape[0] + 1] += lam
    dq = J.T @ dposv(H, err)[1]
    step = float(np.abs(dq).max())
    return dq * (max_step / step) if step > max_step else dq


class PinocchioIK(RestartingIK):
    """Damped least squares (Levenberg-Marquardt) on the arm's reduced Pinocchio model."""

    name = "pinocchio"

    def __init__(
        self,
        robot: RobotModel,
        arm: Arm,
        settings: IKConfig | None = None,
        symmetry: Symmetry = Symmetry.NONE,
        library: SeedLibrary | None = None,
        is_valid: Validity | None = None,
        **overrides,
    ):
        """``settings`` default to the shipped ``planning.ik``; keyword ``overrides`` replace single
        fields (``time_budget_s`` [s] stands for ``time_budget_ms``), e.g.
        ``PinocchioIK(robot, "right", time_budget_s=0.5, is_valid=check)``."""
        super().__init__(robot, arm, ik_settings(settings, **overrides), symmetry, library, is_valid)
        settings = self.settings
        self.model = reduced_arm_model(robot, arm)
        self.data = self.model.createData()
        self.frame_id = self.model.getFrameId(robot.tcp_frame(arm))
        self.damping = settings.damping
        self.max_step = settings.max_step

    def _tcp_pose(self, q_arm: np.ndarray, q_full: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(self.model, self.data, q_arm)
        return pin.updateFramePlacement(self.model, self.data, self.frame_id).homogeneous

    def _error(self, q: np.ndarray, goal: Goal, target: pin.SE3):
        """(error 6-vector, |error|^2, |position error|^2, |rotation error|^2, dM) at ``q``."""
        pin.forwardKinematics(self.model, self.data, q)
        oMf = pin.updateFramePlacement(self.model, self.data, self.frame_id)
        if goal.free_yaw:
            target = pin.SE3(goal.rotation_for(oMf.rotation), goal.T_world_tcp[:3, 3])
        dM = target.actInv(oMf)
        err = pin.log6(dM).vector
        t = dM.translation
        w = err[3:]
        return err, float(err @ err), float(t @ t), float(w @ w), dM

    def _descend(self, q: np.ndarray, q_full: np.ndarray, goal: Goal, deadline: float) -> tuple[np.ndarray, float, float, int]:
        """Levenberg-Marquardt with an adaptive damping: a step that lowers the error is taken and the
        damping shrinks; one that does not is refused and the damping grows. Joints a step would push
        past a limit stop at it and the step is recomputed without them."""
        model, data, fid = self.model, self.data, self.frame_id
        lower, upper = self.lower, self.upper
        tol_p2, tol_r2 = self.tol_position**2, self.tol_rotation**2
        target = pin.SE3(goal.T_world_tcp[:3, :3], goal.T_world_tcp[:3, 3])
        max_step = self.max_step
        lam = self.damping
        err, e2, pe2, re2, dM = self._error(q, goal, target)
        J = None
        checkpoint = e2
        it = 0
        for it in range(1, self.max_iterations + 1):
            if pe2 < tol_p2 and re2 < tol_r2:
                break
            if it % PROGRESS_WINDOW == 0:
                if e2 > PROGRESS_FACTOR * checkpoint or time.perf_counter() > deadline:
                    break
                checkpoint = e2
            if J is None:
                J = pin.Jlog6(dM) @ pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)
            q_try = q - _dls_step(J, err, lam, max_step)
            out = (q_try < lower) | (q_try > upper)
            if out.any():
                q_base = q.copy()
                q_base[out] = np.minimum(np.maximum(q_try[out], lower[out]), upper[out])
                e_base = err + J[:, out] @ (q_base[out] - q[out])
                Jr = J.copy()
                Jr[:, out] = 0.0
                q_try = np.minimum(np.maximum(q_base - _dls_step(Jr, e_base, lam, max_step), lower), upper)
            err_t, e2_t, pe2_t, re2_t, dM_t = self._error(q_try, goal, target)
            if e2_t < e2:
                q, err, e2, pe2, re2, dM = q_try, err_t, e2_t, pe2_t, re2_t, dM_t
                J = None
                lam = max(lam * LAMBDA_DOWN, self.damping)
            else:
                lam *= LAMBDA_UP
                if lam > LAMBDA_MAX:
                    break
        return q, float(np.sqrt(pe2)), float(np.sqrt(re2)), it
