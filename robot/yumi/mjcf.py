"""Emit a :class:`~robot.yumi.description.RobotDescription` into a MuJoCo ``MjSpec``.

The same links, joints, primitives and inertias as the URDF (capsules stay capsules here), plus what
only the simulator needs (:class:`Actuation`): position servos on the 14 arm joints, force-limited
position servos on the gripper fingers (coupled by an equality, as one motor drives both on the
SmartGripper), an adhesion actuator on the suction cup (switched on by the backend only when a seal
forms, see ``robot.backends.suction``), gravity compensation of the arm links (the YuMi controller
compensates gravity), joint armature and damping, and the contact settings of the finger pads and the
cup lip (stiff pads, multi-point convex contacts so a flat cup face rests on three or more points).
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


@dataclass(frozen=True)
class ContactParams:
    """Contact settings of a tool surface: sliding ``friction`` [-], ``solref`` [time constant s,
    damping ratio], ``solimp`` [d0, dwidth, width m], ``condim``; ``margin`` [m] is how far away
    inactive contacts are generated (MuJoCo's ``gap``: they exert no force until touching, but an
    adhesion actuator already pulls through them)."""

    friction: float = 0.8
    solref: tuple[float, float] = (0.004, 1.0)
    solimp: tuple[float, float, float] = (0.95, 0.99, 0.001)
    condim: int = 4
    margin: float = 0.0


@dataclass(frozen=True)
class Actuation:
    """Everything :func:`add_robot` adds for the simulator beyond the description."""

    gains: ServoGains = ServoGains()
    pad: ContactParams = ContactParams()
    cup: ContactParams = ContactParams(friction=1.0, margin=0.003)

    @classmethod
    def from_control(cls, control) -> "Actuation":
        """From ``cfg.control`` (:class:`executive.config.ControlConfig`)."""
        sv, gr, su = control.servo, control.gripper, control.suction
        gains = ServoGains(
            kp_big=sv.kp_big_nm_per_rad, kv_big=sv.kv_big_nms_per_rad, kp_wrist=sv.kp_wrist_nm_per_rad,
            kv_wrist=sv.kv_wrist_nms_per_rad, armature_big=sv.armature_big_kgm2,
            armature_wrist=sv.armature_wrist_kgm2, damping=sv.damping_nms_per_rad,
            finger_kp=gr.kp_n_per_m, finger_kv=gr.kv_ns_per_m,
        )
        pad = ContactParams(gr.friction, tuple(gr.solref), tuple(gr.solimp), gr.condim, 0.0)
        cup = ContactParams(1.0, tuple(su.solref), tuple(su.solimp), 4, su.seal_gap_m)
        return cls(gains, pad, cup)


def finger_ctrl_lower(gains: ServoGains, max_force: float) -> float:
    """The finger servos' lowest set point [m]: far enough past closed (joint 0) that a finger blocked
    anywhere in its stroke pushes with at least ``max_force``; the force limit caps it there."""
    return -1.5 * max_force / gains.finger_kp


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


def add_robot(spec: mujoco.MjSpec, desc: RobotDescription, actuation: Actuation = Actuation()) -> None:
    """Add the robot under ``spec.worldbody`` (the URDF ``world`` link is MuJoCo's world)."""
    gains = actuation.gains
    # A flat face on a flat face (cup lip, finger pads) needs several contact points, not one: keep
    # MuJoCo's multi-point convex collisions on (the default since MuJoCo 4).
    spec.option.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_MULTICCD)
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
    _set_tool_contacts(spec, desc, actuation)
    _couple_fingers(spec, desc)
    _add_actuators(spec, desc, gains)


#: weight of a tool surface's solref/solimp when mixed with an object's: the tool's settings win,
#: while friction stays the larger of the two (MuJoCo's rule for equal priorities)
TOOL_SOLMIX = 1000.0


def _set_contact(g: mujoco.MjsGeom, c: ContactParams) -> None:
    g.solmix = TOOL_SOLMIX
    g.friction = np.array([c.friction, 0.005, 0.0001])
    g.solref = np.asarray(c.solref, dtype=float)
    g.solimp = np.array([*c.solimp, 0.5, 2.0])
    g.condim = c.condim
    # MuJoCo 4: contacts are detected within margin + gap but take part in the solver only within
    # margin, so the inactive band [0, gap) is what an adhesion actuator reaches through.
    g.margin = 0.0
    g.gap = c.margin


def _set_tool_contacts(spec: mujoco.MjSpec, desc: RobotDescription, actuation: Actuation) -> None:
    for tool in desc.tools.values():
        if tool.kind == "gripper":
            fingers = [desc.joint(j).child for j in tool.finger_joints]
            for link in fingers:
                for shape in desc.link(link).shapes:
                    _set_contact(spec.geom(shape.name), actuation.pad)
        else:
            for shape in desc.link(tool.cup_body).shapes:
                _set_contact(spec.geom(shape.name), actuation.cup)


def _couple_fingers(spec: mujoco.MjSpec, desc: RobotDescription) -> None:
    """finger_b = finger_a: one motor moves both fingers symmetrically."""
    for tool in desc.tools.values():
        if tool.kind != "gripper":
            continue
        a, b = tool.finger_joints
        eq = spec.add_equality()
        eq.name = f"couple_{a}"
        eq.type = mujoco.mjtEq.mjEQ_JOINT
        eq.name1, eq.name2 = b, a
        data = np.zeros(len(eq.data))
        data[1] = 1.0  # polycoef: q_b = 0 + 1 * q_a
        eq.data = data
        eq.solref = np.array([0.004, 1.0])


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
        j.armature = 0.01  # [kg] reflected inertia of the finger drive
        j.damping = np.array([0.5, 0.0, 0.0])
        # The fingers' end stops must hold the grip force (MuJoCo's default limit is soft for a 8 g finger).
        j.solref_limit = np.array([0.004, 1.0])
        j.solimp_limit = np.array([0.95, 0.99, 0.001, 0.5, 2.0])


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
                a.ctrlrange = np.array([finger_ctrl_lower(gains, tool.max_force), joint.upper])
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
