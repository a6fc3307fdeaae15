"""The robot: the YuMi model, the MuJoCo world it stands in, and the arm backends that move it.

``robot.yumi`` holds the one description of the arm (numbers in ``yumi.yaml``) and emits the URDF that
Pinocchio and PlaCo load and the MJCF that MuJoCo loads; ``robot.model`` wraps the Pinocchio model
(forward kinematics, joint limits, self-collision); ``robot.world`` composes the robot, the wide table,
the overhead camera and the drop-off zones into one MuJoCo world.
"""
