"""Vectorized kinematics of one arm: forward kinematics, Jacobians and damped least squares IK for
thousands of configurations at once, in numpy.

The YuMi arm is a chain of 7 revolute joints about their local z axes; :class:`ArmChain` takes the
fixed joint placements and the TCP placement from the arm's reduced Pinocchio model (so it is the
same robot; tests check it against Pinocchio) and evaluates N configurations per call. It builds the
reachability map (hundreds of thousands of IK problems) and answers exact batch reachability queries.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from robot.model import RobotModel
from robot.yumi.description import Arm


@dataclass(frozen=True)
class BatchIK:
    """Per problem: the joints found (N x 7), converged (N,), position [m] and rotation [rad] errors (N,)."""

    q: np.ndarray
    converged: np.ndarray
    position_error: np.ndarray
    rotation_error: np.ndarray


def _rz(q: np.ndarray) -> np.ndarray:
    """(N, 4, 4) rotations about z by ``q`` (N,)."""
    c, s = np.cos(q), np.sin(q)
    T = np.zeros((len(q), 4, 4))
    T[:, 0, 0], T[:, 0, 1], T[:, 1, 0], T[:, 1, 1] = c, -s, s, c
    T[:, 2, 2] = T[:, 3, 3] = 1.0
    return T


class ArmChain:
    """The arm's kinematic chain (see the module docstring)."""

    def __init__(self, robot: RobotModel, arm: Arm):
        from planning.ik.pinocchio_solver import reduced_arm_model

        model = reduced_arm_model(robot, arm)
        for j in range(1, model.njoints):
            if model.joints[j].shortname() != "JointModelRZ":
                raise ValueError(f"{model.names[j]} is not a revolute joint about z ({model.joints[j].shortname()})")
        self.arm = arm
        self.placements = np.array([model.jointPlacements[j].homogeneous for j in range(1, model.njoints)])
        frame = model.frames[model.getFrameId(robot.tcp_frame(arm))]
        if frame.parentJoint != model.njoints - 1:
            raise ValueError("the TCP frame must hang off the arm's last joint")
        self.T_last_tcp = frame.placement.homogeneous
        lim = robot.limits(arm)
        self.lower, self.upper = lim.lower, lim.upper

    def forward(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For N configurations (N x 7): ``T_world_tcp`` (N,4,4), joint origins (N,7,3) and joint z axes (N,7,3)."""
        Q = np.atleast_2d(np.asarray(Q, float))
        n = len(Q)
        T = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
        origins = np.empty((n, 7, 3))
        axes = np.empty((n, 7, 3))
        for j in range(7):
            T = T @ self.placements[j]
            origins[:, j] = T[:, :3, 3]
            axes[:, j] = T[:, :3, 2]
            T = T @ _rz(Q[:, j])
        return T @ self.T_last_tcp, origins, axes

    def tcp(self, Q: np.ndarray) -> np.ndarray:
        return self.forward(Q)[0]

    def jacobian(self, T_tcp: np.ndarray, origins: np.ndarray, axes: np.ndarray) -> np.ndarray:
        """(N, 6, 7) geometric Jacobians in world axes (linear velocity of the TCP, then angular)."""
        p = T_tcp[:, None, :3, 3]
        J = np.empty((len(T_tcp), 6, 7))
        J[:, :3, :] = np.cross(axes, p - origins).transpose(0, 2, 1)
        J[:, 3:, :] = axes.transpose(0, 2, 1)
        return J

    def solve(self, T_target: np.ndarray, Q0: np.ndarray, free_yaw: bool = False, iterations: int = 40,
              tol_position: float = 1e-3, tol_rotation: float = 1e-2, damping: float = 1e-3, max_step: float = 0.5) -> BatchIK:
        """Damped least squares from ``Q0`` (N x 7) toward ``T_target`` (N,4,4), all N at once.

        ``free_yaw``: the targets are free about their z axis (suction). Problems stop moving once
        converged; joint limits are enforced by clipping.
        """
        T_target = np.asarray(T_target, float)
        Q = np.clip(np.array(Q0, dtype=float), self.lower, self.upper)
        n = len(Q)
        p_t = T_target[:, :3, 3]
        R_t = T_target[:, :3, :3]
        done = np.zeros(n, bool)
        pe = np.full(n, np.inf)
        re = np.full(n, np.inf)
        eye = np.eye(6)
        for _ in range(iterations + 1):
            act = ~done
            if not act.any():
                break
            T, origins, axes = self.forward(Q[act])
            R = T[:, :3, :3]
            Rt = R_t[act]
            if free_yaw:
                M = np.einsum("nji,njk->nik", Rt, R)  # R_t^T R
                psi = np.arctan2(M[:, 1, 0] - M[:, 0, 1], M[:, 0, 0] + M[:, 1, 1])
                Rt = Rt @ _rz(psi)[:, :3, :3]
            e_p = p_t[act] - T[:, :3, 3]
            e_r = Rotation.from_matrix(Rt @ np.transpose(R, (0, 2, 1))).as_rotvec()
            pe_a, re_a = np.linalg.norm(e_p, axis=1), np.linalg.norm(e_r, axis=1)
            pe[act], re[act] = pe_a, re_a
            ok = (pe_a < tol_position) & (re_a < tol_rotation)
            idx = np.flatnonzero(act)
            done[idx[ok]] = True
            if _ == iterations:
                break
            move = ~ok
            if not move.any():
                break
            J = self.jacobian(T[move], origins[move], axes[move])
            e = np.concatenate([e_p[move], e_r[move]], axis=1)
            lam = damping + 0.1 * np.einsum("ni,ni->n", e, e)
            H = J @ np.transpose(J, (0, 2, 1)) + lam[:, None, None] * eye
            dq = np.einsum("nji,nj->ni", J, np.linalg.solve(H, e[..., None])[..., 0])
            step = np.max(np.abs(dq), axis=1)
            dq *= np.minimum(1.0, max_step / np.maximum(step, 1e-12))[:, None]
            rows = idx[move]
            Q[rows] = np.clip(Q[rows] + dq, self.lower, self.upper)
        return BatchIK(Q, done, pe, re)
