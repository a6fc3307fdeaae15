"""The YuMi description: links, joints, collision primitives and inertias, built from ``yumi.yaml``.

This is the single source of the robot's numbers. :func:`build_description` turns the data file plus
the tool configuration (which arm carries which tool, the cup radius) into a
:class:`RobotDescription`; :func:`to_urdf` emits it as URDF for Pinocchio and PlaCo, and
``robot.yumi.mjcf`` adds the same description to a MuJoCo ``MjSpec``.

Frames (all URDF links, MuJoCo bodies or sites of the same name):
``world`` (table top under the robot) -> ``yumi_body`` (0.1 m up) -> ``yumi_link_{1..7}_{l,r}`` ->
``flange_{l,r}`` (ABB tool0) -> tool links -> ``tcp_{l,r}`` (z = approach direction).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Literal

import numpy as np
import yaml

from robot.transforms import T_from_xyz_rpy, make_T, matrix_to_rpy

DATA_FILE = Path(__file__).with_name("yumi.yaml")

Arm = Literal["left", "right"]
ToolKind = Literal["gripper", "suction"]
ARMS: tuple[Arm, Arm] = ("left", "right")
SUFFIX = {"left": "l", "right": "r"}
#: Self-collision is checked only between links more than this many joints apart.
MIN_JOINT_DISTANCE = 2
#: Physical (kinematic) order of the ABB axes along each arm.
PHYSICAL_AXIS_ORDER = (1, 2, 7, 3, 4, 5, 6)


# ----------------------------------------------------------------------------------------------
# Data types
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Shape:
    """A collision primitive in its link's frame.

    ``kind`` box: ``size`` = half extents (x, y, z) [m]; capsule / cylinder: ``size`` = (radius,
    half length) [m] along the shape's own z axis. ``T_link_shape`` places the shape in the link.
    """

    name: str
    kind: Literal["box", "capsule", "cylinder"]
    size: tuple[float, ...]
    T_link_shape: np.ndarray = field(repr=False)

    def volume(self) -> float:
        if self.kind == "box":
            hx, hy, hz = self.size
            return 8.0 * hx * hy * hz
        r, h = self.size
        cyl = np.pi * r**2 * 2.0 * h
        return cyl + (4.0 / 3.0 * np.pi * r**3 if self.kind == "capsule" else 0.0)

    def inertia_about_com(self, mass: float) -> np.ndarray:
        """Inertia tensor [kg m^2] of a solid shape of this mass, about its centre, in shape axes."""
        if self.kind == "box":
            a, b, c = (2.0 * s for s in self.size)
            return mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
        r, h = self.size
        L = 2.0 * h
        if self.kind == "cylinder":
            i_perp = mass * (3.0 * r * r + L * L) / 12.0
            return np.diag([i_perp, i_perp, 0.5 * mass * r * r])
        # Capsule: a cylinder plus two hemispheres (exact solid-capsule formula).
        v_cyl, v_hs = np.pi * r * r * L, 2.0 / 3.0 * np.pi * r**3
        m_cyl = mass * v_cyl / (v_cyl + 2.0 * v_hs)
        m_hs = (mass - m_cyl) / 2.0
        i_axis = 0.5 * m_cyl * r * r + 2.0 * m_hs * 0.4 * r * r
        i_perp = m_cyl * (L * L / 12.0 + r * r / 4.0) + 2.0 * m_hs * (
            83.0 / 320.0 * r * r + (L / 2.0 + 3.0 * r / 8.0) ** 2
        )
        return np.diag([i_perp, i_perp, i_axis])


@dataclass(frozen=True)
class Inertial:
    """Mass [kg], centre of mass in the link frame [m], inertia about the COM in link axes [kg m^2]."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True)
class Link:
    name: str
    inertial: Inertial | None
    shapes: tuple[Shape, ...]
    #: ``body``, ``arm`` or ``tool``; which arm a link belongs to is :attr:`arm`.
    group: str
    arm: Arm | None = None
    rgba: tuple[float, float, float, float] = (0.85, 0.85, 0.87, 1.0)


@dataclass(frozen=True)
class Joint:
    """A joint from ``parent`` to ``child``; it turns about / slides along ``axis`` of the child frame."""

    name: str
    kind: Literal["revolute", "prismatic", "fixed"]
    parent: str
    child: str
    T_parent_child: np.ndarray = field(repr=False)
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    lower: float = 0.0  # [rad] or [m]
    upper: float = 0.0
    velocity: float = 0.0  # [rad/s] or [m/s]
    acceleration: float = 0.0  # [rad/s^2] or [m/s^2]
    jerk: float = 0.0  # [rad/s^3] or [m/s^3]
    effort: float = 0.0  # [N m] or [N]
    arm: Arm | None = None
    abb_axis: int | None = None


@dataclass(frozen=True)
class ToolSpec:
    """What an arm carries: the tool kind and the names of its frames and joints."""

    kind: ToolKind
    arm: Arm
    tcp_frame: str
    flange_frame: str
    finger_joints: tuple[str, ...] = ()  # gripper only
    max_opening: float = 0.0  # [m] gripper gap
    max_force: float = 0.0  # [N] gripper
    finger_velocity: float = 0.0  # [m/s] per finger
    cup_body: str = ""  # suction only
    cup_radius: float = 0.0  # [m]
    max_hold_force: float = 0.0  # [N] suction at a perfect seal
    T_flange_tcp: np.ndarray = field(default_factory=lambda: np.eye(4), repr=False)


@dataclass(frozen=True)
class RobotDescription:
    name: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]
    tools: dict[Arm, ToolSpec]
    #: The 7 arm joint names per arm, in kinematic order 1, 2, 7, 3, 4, 5, 6.
    arm_joints: dict[Arm, tuple[str, ...]]
    body_height: float  # [m] yumi_body above the table top
    max_tcp_speed: float  # [m/s]
    max_tcp_acceleration: float  # [m/s^2]
    payload: float  # [kg]

    def link(self, name: str) -> Link:
        for link in self.links:
            if link.name == name:
                return link
        raise KeyError(f"no link {name!r}; links: {', '.join(x.name for x in self.links)}")

    def joint(self, name: str) -> Joint:
        for joint in self.joints:
            if joint.name == name:
                return joint
        raise KeyError(f"no joint {name!r}; joints: {', '.join(x.name for x in self.joints)}")

    @property
    def total_mass(self) -> float:
        return sum(link.inertial.mass for link in self.links if link.inertial is not None)

    def children(self, parent: str) -> list[Joint]:
        return [j for j in self.joints if j.parent == parent]

    def joint_distance(self, link_a: str, link_b: str) -> int:
        """Movable joints on the kinematic path between two links (0: rigidly connected)."""
        up = {j.child: j for j in self.joints}

        def chain(link: str) -> list[tuple[str, int]]:
            out, moving = [(link, 0)], 0
            while link in up:
                j = up[link]
                moving += j.kind != "fixed"
                link = j.parent
                out.append((link, moving))
            return out

        ca, cb = dict(chain(link_a)), dict(chain(link_b))
        return min(ca[k] + cb[k] for k in ca.keys() & cb.keys())

    def self_collision_excluded(self, link_a: str, link_b: str) -> bool:
        """Whether a pair of links is left out of self-collision checks.

        Links at most :data:`MIN_JOINT_DISTANCE` joints apart are: their enclosing capsules overlap
        around every joint, and the joint limits keep such neighbours apart on the real arm (ABB's
        limits are its own protection within an arm).
        """
        return self.joint_distance(link_a, link_b) <= MIN_JOINT_DISTANCE


# ----------------------------------------------------------------------------------------------
# Building
# ----------------------------------------------------------------------------------------------
def _capsule(name: str, p0, p1, radius: float) -> Shape:
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    axis = p1 - p0
    half = 0.5 * float(np.linalg.norm(axis))
    return Shape(name, "capsule", (float(radius), half), make_T(_frame_with_z(axis), 0.5 * (p0 + p1)))


def _frame_with_z(z: np.ndarray) -> np.ndarray:
    """A rotation whose z axis is ``z`` (any x, y)."""
    n = float(np.linalg.norm(z))
    if n < 1e-12:
        return np.eye(3)
    z = z / n
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _box(name: str, center, half_size) -> Shape:
    return Shape(name, "box", tuple(float(v) for v in half_size), make_T(None, center))


def _cylinder(name: str, radius: float, z0: float, z1: float) -> Shape:
    return Shape(name, "cylinder", (float(radius), 0.5 * (z1 - z0)), make_T(None, [0.0, 0.0, 0.5 * (z0 + z1)]))


def _inertial_from_shapes(shapes: tuple[Shape, ...], mass: float) -> Inertial:
    """Spread ``mass`` over the shapes by volume and combine their inertias (parallel axes)."""
    volumes = np.array([s.volume() for s in shapes])
    masses = mass * volumes / volumes.sum()
    com = sum(m * s.T_link_shape[:3, 3] for m, s in zip(masses, shapes)) / mass
    inertia = np.zeros((3, 3))
    for m, s in zip(masses, shapes):
        R, d = s.T_link_shape[:3, :3], s.T_link_shape[:3, 3] - com
        inertia += R @ s.inertia_about_com(m) @ R.T + m * (d @ d * np.eye(3) - np.outer(d, d))
    return Inertial(float(mass), np.asarray(com), inertia)


@lru_cache(maxsize=1)
def load_data() -> dict:
    """The raw numbers of ``yumi.yaml``."""
    return yaml.safe_load(DATA_FILE.read_text())


def build_description(
    tools: dict[str, str] | None = None,
    cup_radius: float | None = None,
    max_hold_force: float | None = None,
    max_grip_force: float | None = None,
) -> RobotDescription:
    """The YuMi with a tool on each arm.

    Args:
        tools: ``{"left": "suction", "right": "gripper"}`` by default; each value ``gripper`` or
            ``suction``.
        cup_radius: suction cup radius [m]; default from ``yumi.yaml``.
        max_hold_force: suction hold force at a perfect seal [N]; default from ``yumi.yaml``.
        max_grip_force: gripper force limit [N] (at most ABB's 20 N).
    """
    data = load_data()
    tools = dict(tools or {"left": "suction", "right": "gripper"})
    for arm in ARMS:
        if tools.get(arm) not in ("gripper", "suction"):
            raise ValueError(f"tool for arm {arm!r} must be 'gripper' or 'suction', got {tools.get(arm)!r}")

    links: list[Link] = []
    joints: list[Joint] = []
    body_h = float(data["base"]["body_height_above_table"])
    joints.append(Joint("world_to_yumi_body", "fixed", "world", "yumi_body", make_T(None, [0, 0, body_h])))
    links.append(Link("world", None, (), "body"))
    body_shapes = tuple(_box(b["name"], b["center"], b["half_size"]) for b in data["base"]["collision_boxes"])

    arm_data = data["arm"]
    density = float(arm_data["link_density"])
    arm_links: list[Link] = []
    arm_joint_names: dict[Arm, tuple[str, ...]] = {}
    tool_specs: dict[Arm, ToolSpec] = {}
    for arm in ARMS:
        s = SUFFIX[arm]
        names = []
        for i, jd in enumerate(data["chains"][arm]):
            ax = int(jd["abb_axis"])
            link_index = i + 1  # link N is the child of the N-th joint in physical order
            child = f"yumi_link_{link_index}_{s}"
            shapes = []
            for k, c in enumerate(data["link_collision"][link_index]):
                if "cylinder" in c:
                    cyl = c["cylinder"]
                    shapes.append(_cylinder(f"{child}_c{k}", cyl["radius"], *cyl["z_range"]))
                else:
                    shapes.append(_capsule(f"{child}_c{k}", c["p0"], c["p1"], c["radius"]))
            shapes_t = tuple(shapes)
            mass = density * sum(sh.volume() for sh in shapes_t)
            link = Link(child, _inertial_from_shapes(shapes_t, mass), shapes_t, "arm", arm)
            arm_links.append(link)
            name = f"yumi_joint_{ax}_{s}"
            names.append(name)
            joints.append(
                Joint(
                    name,
                    "revolute",
                    jd["parent"],
                    child,
                    T_from_xyz_rpy(jd["xyz"], jd["rpy"]),
                    lower=float(jd["limit"][0]),
                    upper=float(jd["limit"][1]),
                    velocity=float(jd["velocity"]),
                    acceleration=float(arm_data["acceleration_limit"][ax]),
                    jerk=float(arm_data["jerk_limit"][ax]),
                    effort=300.0,
                    arm=arm,
                    abb_axis=ax,
                )
            )
        arm_joint_names[arm] = tuple(names)
        fl = arm_data["flange_from_link_7"]
        flange = f"flange_{s}"
        joints.append(Joint(f"{flange}_joint", "fixed", f"yumi_link_7_{s}", flange, T_from_xyz_rpy(fl["xyz"], fl["rpy"]), arm=arm))
        tool_links, tool_joints, spec = _build_tool(tools[arm], arm, data["tools"], cup_radius, max_hold_force, max_grip_force)
        arm_links.extend(tool_links)
        joints.extend(tool_joints)
        tool_specs[arm] = spec

    total = float(data["base"]["robot_total_mass"])
    arms_and_tools = sum(link.inertial.mass for link in arm_links if link.inertial is not None)
    body = Link("yumi_body", _inertial_from_shapes(body_shapes, total - arms_and_tools), body_shapes, "body",
                rgba=(0.75, 0.75, 0.78, 1.0))
    links.append(body)
    links.extend(arm_links)
    return RobotDescription(
        name="yumi",
        links=tuple(links),
        joints=tuple(joints),
        tools=tool_specs,
        arm_joints=arm_joint_names,
        body_height=body_h,
        max_tcp_speed=float(arm_data["max_tcp_speed"]),
        max_tcp_acceleration=float(arm_data["max_tcp_acceleration"]),
        payload=float(arm_data["payload"]),
    )


def _build_tool(kind: str, arm: Arm, tools_data: dict, cup_radius, max_hold_force, max_grip_force):
    s = SUFFIX[arm]
    flange = f"flange_{s}"
    links: list[Link] = []
    joints: list[Joint] = []
    tool_rgba = (0.25, 0.25, 0.28, 1.0)
    if kind == "gripper":
        g = tools_data["gripper"]
        housing = (_box(f"gripper_{s}_housing", g["housing"]["center"], g["housing"]["half_size"]),)
        links.append(Link(flange, _inertial_from_shapes(housing, float(g["mass"])), housing, "tool", arm, tool_rgba))
        fb = g["finger_box"]
        lo, hi = np.asarray(fb["min"], float), np.asarray(fb["max"], float)
        stroke = g["finger_stroke"]
        force = float(g["max_force"]) if max_grip_force is None else float(max_grip_force)
        if not 0.0 < force <= float(g["max_force"]):
            raise ValueError(f"gripper force must be in (0, {g['max_force']}] N, got {force}")
        finger_joints = []
        for tag, sign, yaw in (("a", -1.0, 0.0), ("b", 1.0, np.pi)):
            child = f"gripper_{s}_finger_{tag}"
            shape = (_box(f"{child}_pad", 0.5 * (lo + hi), 0.5 * (hi - lo)),)
            links.append(Link(child, _inertial_from_shapes(shape, float(g["finger_mass"])), shape, "tool", arm, tool_rgba))
            jname = f"gripper_{s}_joint_{tag}"
            finger_joints.append(jname)
            # The finger frame's -x points away from the gap; the joint moves the finger along it.
            T = make_T(_rz(yaw), [0.0, sign * float(g["finger_joint_y"]), float(g["finger_joint_z"])])
            joints.append(
                Joint(jname, "prismatic", flange, child, T, axis=(-1.0, 0.0, 0.0), lower=float(stroke[0]),
                      upper=float(stroke[1]), velocity=float(g["finger_velocity"]), acceleration=1.0, jerk=100.0,
                      effort=force, arm=arm)
            )
        T_flange_tcp = T_from_xyz_rpy(g["tcp"]["xyz"], g["tcp"]["rpy"])
        joints.append(Joint(f"tcp_{s}_joint", "fixed", flange, f"tcp_{s}", T_flange_tcp, arm=arm))
        links.append(Link(f"tcp_{s}", None, (), "tool", arm))
        spec = ToolSpec("gripper", arm, f"tcp_{s}", flange, tuple(finger_joints), max_opening=2.0 * float(stroke[1]),
                        max_force=force, finger_velocity=float(g["finger_velocity"]), T_flange_tcp=T_flange_tcp)
        return links, joints, spec

    sd = tools_data["suction"]
    r_cup = float(sd["cup_radius"] if cup_radius is None else cup_radius)
    if not 0.003 <= r_cup <= 0.03:
        raise ValueError(f"suction cup radius must be in [0.003, 0.03] m, got {r_cup}")
    hold = float(sd["max_hold_force"] if max_hold_force is None else max_hold_force)
    length, h_cup = float(sd["length"]), float(sd["cup_height"])
    z_housing_top = sd["housing"]["center"][2] + sd["housing"]["half_size"][2]
    housing = (
        _box(f"suction_{s}_housing", sd["housing"]["center"], sd["housing"]["half_size"]),
        _cylinder(f"suction_{s}_tube", float(sd["tube_radius"]), z_housing_top, length - h_cup),
    )
    links.append(Link(flange, _inertial_from_shapes(housing, float(sd["mass"])), housing, "tool", arm, tool_rgba))
    cup = f"suction_{s}_cup"
    # The cup body's frame sits at the cup face (the TCP), its geometry extends back toward the flange.
    cup_shape = (_cylinder(f"{cup}_lip", r_cup, -h_cup, 0.0),)
    links.append(Link(cup, _inertial_from_shapes(cup_shape, 0.0075), cup_shape, "tool", arm, (0.2, 0.45, 0.8, 1.0)))
    T_flange_tcp = make_T(None, [0.0, 0.0, length])
    joints.append(Joint(f"{cup}_joint", "fixed", flange, cup, T_flange_tcp, arm=arm))
    joints.append(Joint(f"tcp_{s}_joint", "fixed", cup, f"tcp_{s}", np.eye(4), arm=arm))
    links.append(Link(f"tcp_{s}", None, (), "tool", arm))
    spec = ToolSpec("suction", arm, f"tcp_{s}", flange, cup_body=cup, cup_radius=r_cup, max_hold_force=hold,
                    T_flange_tcp=T_flange_tcp)
    return links, joints, spec


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# ----------------------------------------------------------------------------------------------
# URDF
# ----------------------------------------------------------------------------------------------
def _fmt(v) -> str:
    return " ".join(f"{float(x):.10g}" for x in v)


def _origin(T: np.ndarray) -> str:
    return f'<origin xyz="{_fmt(T[:3, 3])}" rpy="{_fmt(matrix_to_rpy(T[:3, :3]))}"/>'


def to_urdf(desc: RobotDescription) -> str:
    """The description as URDF text. Capsules become a cylinder plus two spheres (URDF has no capsule)."""
    out = [f'<?xml version="1.0"?>\n<robot name="{desc.name}">',
           "  <!-- Generated by robot/yumi/description.py from robot/yumi/yumi.yaml; do not edit. -->"]
    for link in desc.links:
        out.append(f'  <link name="{link.name}">')
        if link.inertial is not None:
            I = link.inertial.inertia
            out.append(
                f'    <inertial><origin xyz="{_fmt(link.inertial.com)}" rpy="0 0 0"/><mass value="{link.inertial.mass:.10g}"/>'
                f'<inertia ixx="{I[0, 0]:.10g}" ixy="{I[0, 1]:.10g}" ixz="{I[0, 2]:.10g}" iyy="{I[1, 1]:.10g}" '
                f'iyz="{I[1, 2]:.10g}" izz="{I[2, 2]:.10g}"/></inertial>'
            )
        for shape in link.shapes:
            for part_T, geom in _urdf_parts(shape):
                out.append(f'    <collision name="{shape.name}">{_origin(part_T)}<geometry>{geom}</geometry></collision>')
        out.append("  </link>")
    for j in desc.joints:
        out.append(f'  <joint name="{j.name}" type="{j.kind}">')
        out.append(f'    <parent link="{j.parent}"/><child link="{j.child}"/>{_origin(j.T_parent_child)}')
        if j.kind != "fixed":
            out.append(
                f'    <axis xyz="{_fmt(j.axis)}"/><limit lower="{j.lower:.10g}" upper="{j.upper:.10g}" '
                f'effort="{j.effort:.10g}" velocity="{j.velocity:.10g}"/>'
            )
        out.append("  </joint>")
    out.append("</robot>\n")
    return "\n".join(out)


def _urdf_parts(shape: Shape):
    T = shape.T_link_shape
    if shape.kind == "box":
        yield T, f'<box size="{_fmt(2.0 * np.asarray(shape.size))}"/>'
        return
    r, h = shape.size
    yield T, f'<cylinder radius="{r:.10g}" length="{2.0 * h:.10g}"/>'
    if shape.kind == "capsule":
        for sign in (-1.0, 1.0):
            yield T @ make_T(None, [0.0, 0.0, sign * h]), f'<sphere radius="{r:.10g}"/>'
