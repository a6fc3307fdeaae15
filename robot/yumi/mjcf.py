"""Emit a :class:`~robot.yumi.description.RobotDescription` into a MuJoCo ``MjSpec``.

The same links, joints, primitives and inertias as the URDF (capsules stay capsules here), plus what
only the simulator needs: position servos on the 14 arm joints and the gripper fingers, an adhesion
actuator on the suction cup, gravity compensation of the arm links (the YuMi controller compensates
gravity), joint armature and damping.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robot.transforms import matrix_to_quat_wxyz
from robot.yumi.description import Joint, Link, RobotDescription, Shape

#: MuJoCo collision bits: the robot and the tools collide with objects and the table (bit 0),
#: objects collide with everything. The robot's own links only meet through bit 1 (arm vs arm).
ROBOT_CONTYPE = 1
ROBOT_CONAFFINITY = 1


@dataclass(frozen=True)
class ServoGains:
    """Joint servo settings of the simulated controller.

    ``kp`` [N m/rad] and ``kv`` [N m s/rad] per arm joint (big axes 1/2/7/3, wrist axes 4/5/6);
    ``armature`` [kg m^2] is the reflected rotor inertia that keeps the stiff servos stable.
    """

    kp_big: float = 3000.0
    kv_big: float = 120.0
    kp_wrist: float = 600.0
    kv_wrist: float = 15.0
    armature_big: float = 0.1
    armature_wrist: float = 0.02
    damping: float = 0.5
    finger_kp: float = 2000.0  # [N/m]
    finger_kv: float = 40.0  # [N s/m]


def _add_geom(body: mujoco.MjsBody, shape: Shape, rgba, group: int) -> mujoco.MjsGeom:
    T = shape.T_link_shape
    g = body.add_geom()
    g.name = shape.name
    g.pos = T[:3, 3]
    g.quat = matrix_to_quat_wxyz(T[:3, :3])
    if shape.kind == "box":
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.size = np.asarray(shape.size)
    elif shape.kind == "capsule":
        g.type = mujoco.mjtGeom.mjGEOM_CAPSULE
        g.size = np.array([shape.size[0], shape.size[1], 0.0])
    else:
        g.type = mujoco.mjtGeom.mjGEOM_CYLINDER
        g.size = np.array([shape.size[0], shape.size[1], 0.0])
    g.rgba = np.asarray(rgba)
    g.contype = ROBOT_CONTYPE
    g.conaffinity = ROBOT_CONAFFINITY
    g.group = group
    # Inertias are given explicitly per body; geoms only carry shape.
    g.mass = 0.0
    g.density = 0.0
    return g


def add_robot(spec: mujoco.MjSpec, desc: RobotDescription, gains: ServoGains = ServoGains()) -> None:
    """Add the robot under ``spec.worldbody`` (the URDF ``world`` link is MuJoCo's world)."""
    links = {link.name: link for link in desc.links}
    massless_sites: dict[str, str] = {}

    def build(parent_body: mujoco.MjsBody, parent_name: str) -> None:
        for joint in desc.children(parent_name):
            link = links[joint.child]
            if link.inertial is None and not link.shapes:
                site = parent_body.add_site()
                site.name = link.name
                site.pos = joint.T_parent_child[:3, 3]
                site.quat = matrix_to_quat_wxyz(joint.T_parent_child[:3, :3])
                site.size = np.array([0.004, 0.004, 0.004])
                site.rgba = np.array([1.0, 0.2, 0.2, 0.6])
                site.group = 4
                massless_sites[link.name] = parent_name
                build(parent_body, link.name)  # (no children expected)
                continue
            body = parent_body.add_body()
            body.name = link.name
            body.pos = joint.T_parent_child[:3, 3]
            body.quat = matrix_to_quat_wxyz(joint.T_parent_child[:3, :3])
            _set_inertial(body, link)
            if link.group in ("arm", "tool"):
                body.gravcomp = 1.0
            if joint.kind != "fixed":
                _add_joint(body, joint, gains)
            for shape in link.shapes:
                _add_geom(body, shape, link.rgba, group=2 if link.group == "body" else 1)
            build(body, link.name)

    build(spec.worldbody, "world")
    _exclude_neighbours(spec, desc)
    _add_actuators(spec, desc, gains)


def _exclude_neighbours(spec: mujoco.MjSpec, desc: RobotDescription) -> None:
    """Exclude contacts between robot links that the self-collision model leaves out too."""
    with_geoms = [link.name for link in desc.links if link.shapes]
    for i, a in enumerate(with_geoms):
        for b in with_geoms[i + 1:]:
            if desc.self_collision_excluded(a, b):
                ex = spec.add_exclude()
                ex.bodyname1, ex.bodyname2 = a, b


def _set_inertial(body: mujoco.MjsBody, link: Link) -> None:
    if link.inertial is None:
        return
    inertial = link.inertial
    body.explicitinertial = True
    body.mass = inertial.mass
    body.ipos = inertial.com
    I = inertial.inertia
    body.fullinertia = np.array([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])


def _add_joint(body: mujoco.MjsBody, joint: Joint, gains: ServoGains) -> None:
    j = body.add_joint()
    j.name = joint.name
    j.type = mujoco.mjtJoint.mjJNT_HINGE if joint.kind == "revolute" else mujoco.mjtJoint.mjJNT_SLIDE
    j.axis = np.asarray(joint.axis, dtype=float)
    j.range = np.array([joint.lower, joint.upper])
    j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
    if joint.kind == "revolute":
        wrist = joint.abb_axis in (4, 5, 6)
        j.armature = gains.armature_wrist if wrist else gains.armature_big
        j.damping = np.array([gains.damping, 0.0, 0.0])
    else:
        j.armature = 0.001
        j.damping = np.array([0.5, 0.0, 0.0])


def _add_actuators(spec: mujoco.MjSpec, desc: RobotDescription, gains: ServoGains) -> None:
    for arm, names in desc.arm_joints.items():
        for name in names:
            joint = desc.joint(name)
            wrist = joint.abb_axis in (4, 5, 6)
            a = spec.add_actuator()
            a.name = f"servo_{name}"
            a.target = name
            a.trntype = mujoco.mjtTrn.mjTRN_JOINT
            a.set_to_position(kp=gains.kp_wrist if wrist else gains.kp_big, kv=gains.kv_wrist if wrist else gains.kv_big)
            a.ctrlrange = np.array([joint.lower, joint.upper])
            a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    for arm, tool in desc.tools.items():
        if tool.kind == "gripper":
            for name in tool.finger_joints:
                joint = desc.joint(name)
                a = spec.add_actuator()
                a.name = f"servo_{name}"
                a.target = name
                a.trntype = mujoco.mjtTrn.mjTRN_JOINT
                a.set_to_position(kp=gains.finger_kp, kv=gains.finger_kv)
                a.ctrlrange = np.array([joint.lower, joint.upper])
                a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
                a.forcerange = np.array([-tool.max_force, tool.max_force])
                a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        else:
            a = spec.add_actuator()
            a.name = f"adhesion_{tool.cup_body}"
            a.target = tool.cup_body
            a.trntype = mujoco.mjtTrn.mjTRN_BODY
            a.set_to_adhesion(gain=tool.max_hold_force)
            a.ctrlrange = np.array([0.0, 1.0])
            a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
