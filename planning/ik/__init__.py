"""Inverse kinematics for one arm: a target tool pose in, an :class:`IKResult` out.

Two solvers share the :class:`IKSolver` interface: :class:`PinocchioIK` (damped least squares with
joint limits) and, in ``placo_solver``, PlaCo's ``KinematicsSolver``.
"""

from planning.ik.result import IKResult, IKStatus
from planning.ik.pinocchio_solver import PinocchioIK

__all__ = ["IKResult", "IKStatus", "PinocchioIK"]
