"""Arm backends: what the executive moves the robot and its tools through.

:class:`~robot.backends.base.ArmBackend` is the one interface (start a trajectory and return at once,
poll its progress, stop; open/close the gripper, switch the suction; read joint, finger and vacuum
sensors; step in lockstep with the caller). Two backends implement it: ``mujoco``
(:mod:`robot.backends.mujoco_backend`, physics: servos, friction grasps, a suction seal that must
form) and ``kinematic`` (:mod:`robot.backends.kinematic_backend`, ideal tracking and geometric
attach rules, for fast executive debugging). :func:`~robot.backends.registry.make_backend` builds the
one named by ``robot.backend`` in the config.

This package's ``__init__`` and :mod:`robot.backends.registry` import no simulator, so the config
can validate backend names cheaply.
"""
