"""The MuJoCo world: the YuMi on the wide table, the overhead depth camera and the drop-off bins.

:func:`build_world_spec` composes a ``MjSpec`` from the robot description and the world config, so
further things (scene objects) can be added before compiling; :class:`World` holds the compiled model
and data. The world frame is the table top under the robot (see INTERFACES.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from executive.config import PgsConfig
from robot.objects import ObjectRecord, SceneObject, add_object, body_name
from robot.transforms import matrix_to_quat_wxyz, rot_z
from robot.yumi.description import ARMS, RobotDescription, build_description
from robot.yumi.mjcf import Actuation, add_robot

OVERHEAD_CAMERA = "overhead"
VIEW_CAMERA = "view"
TABLE_GEOM = "table"
#: Behind the clearing area the physical table carries the robot and the drop-off bins.
TABLE_BACK_X = -0.45  # [m]
#: MuJoCo camera axes in world for a camera looking straight down with image x along world -y:
#: camera x = -y_world, camera y (image up) = +x_world, camera z (backwards) = +z_world.
R_WORLD_MJCAM = rot_z(-np.pi / 2)


def description_from_config(cfg: PgsConfig) -> RobotDescription:
    r = cfg.robot
    return build_description(
        tools={"left": r.tools.left, "right": r.tools.right},
        cup_radius=r.suction_cup_radius,
        max_hold_force=r.suction_hold_force,
        max_grip_force=r.gripper_force,
    )


def _box(body, name, center, half, rgba, contype=1, conaffinity=1, group=0):
    g = body.add_geom()
    g.name = name
    g.type = mujoco.mjtGeom.mjGEOM_BOX
    g.pos = np.asarray(center, dtype=float)
    g.size = np.asarray(half, dtype=float)
    g.rgba = np.asarray(rgba, dtype=float)
    g.contype, g.conaffinity, g.group = contype, conaffinity, group
    return g


def build_world_spec(cfg: PgsConfig, desc: RobotDescription | None = None) -> mujoco.MjSpec:
    """The world as an editable ``MjSpec`` (robot, table, cameras, bins, home keyframe)."""
    desc = desc or description_from_config(cfg)
    spec = mujoco.MjSpec()
    spec.modelname = "pgs_world"
    spec.compiler.degree = False  # every angle in this project is in radians
    spec.option.timestep = cfg.sim.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    cam = cfg.world.camera
    spec.visual.global_.offwidth = max(1280, cam.resolution[0])
    spec.visual.global_.offheight = max(960, cam.resolution[1])
    spec.visual.map.znear = 0.01
    spec.stat.extent = 1.5
    spec.stat.center = np.array([0.3, 0.0, 0.3])

    wb = spec.worldbody
    light = wb.add_light()
    light.pos = np.array([0.4, 0.0, 2.0])
    light.dir = np.array([0.0, 0.0, -1.0])
    light.diffuse = np.array([0.8, 0.8, 0.8])
    light2 = wb.add_light()
    light2.pos = np.array([1.5, 0.8, 1.5])
    light2.dir = np.array([-0.6, -0.3, -0.7])
    light2.diffuse = np.array([0.3, 0.3, 0.3])

    t = cfg.world.table
    (x0, x1), (y0, y1) = t.x_range, t.y_range
    top = _box(wb, TABLE_GEOM, [(TABLE_BACK_X + x1) / 2, (y0 + y1) / 2, -t.thickness / 2],
               [(x1 - TABLE_BACK_X) / 2, (y1 - y0) / 2, t.thickness / 2], [0.55, 0.45, 0.35, 1.0])
    top.friction = np.array([t.friction, 0.005, 0.0001])
    # A stiff table top (the default contact is soft for light objects: a 70 g box pressed with 25 N
    # sank 3 mm); its solref/solimp win over the objects' when mixed.
    top.solref, top.solimp, top.solmix = np.array([0.004, 1.0]), np.array([0.95, 0.99, 0.001, 0.5, 2.0]), 1000.0
    # The clearing area, drawn on the table top (visual only).
    _box(wb, "clearing_area", [(x0 + x1) / 2, (y0 + y1) / 2, 0.0002], [(x1 - x0) / 2, (y1 - y0) / 2, 0.0002],
         [0.82, 0.8, 0.74, 1.0], contype=0, conaffinity=0, group=1)

    d = cfg.world.dropoff
    for arm in ARMS:
        cx, cy = getattr(d, arm)
        bx, by, bh = d.bin_size
        w = 0.005  # [m] wall thickness
        bin_body = wb.add_body()
        bin_body.name = f"dropoff_{arm}"
        bin_body.pos = np.array([cx, cy, 0.0])
        rgba = [0.3, 0.5, 0.3, 1.0] if arm == "left" else [0.3, 0.3, 0.55, 1.0]
        _box(bin_body, f"dropoff_{arm}_floor", [0, 0, w / 2], [bx / 2 + w, by / 2 + w, w / 2], rgba)
        for k, (px, py, hx, hy) in enumerate([(bx / 2 + w / 2, 0, w / 2, by / 2 + w), (-bx / 2 - w / 2, 0, w / 2, by / 2 + w),
                                               (0, by / 2 + w / 2, bx / 2 + w, w / 2), (0, -by / 2 - w / 2, bx / 2 + w, w / 2)]):
            _box(bin_body, f"dropoff_{arm}_wall{k}", [px, py, bh / 2], [hx, hy, bh / 2], rgba)

    c = wb.add_camera()
    c.name = OVERHEAD_CAMERA
    c.pos = np.asarray(cam.position, dtype=float)
    c.quat = matrix_to_quat_wxyz(R_WORLD_MJCAM)
    c.fovy = cam.fovy_deg
    v = wb.add_camera()
    v.name = VIEW_CAMERA
    v.pos = np.array([1.55, -0.35, 1.05])
    v.mode = mujoco.mjtCamLight.mjCAMLIGHT_TARGETBODY
    v.targetbody = "clearing_target"
    target = wb.add_body()
    target.name = "clearing_target"
    target.pos = np.array([t.center[0], t.center[1], 0.1])

    add_robot(spec, desc, Actuation.from_control(cfg.control))
    key = spec.add_key()
    key.name = "home"
    return spec


def home_qpos(model: mujoco.MjModel, cfg: PgsConfig, desc: RobotDescription) -> np.ndarray:
    """``qpos`` with both arms at home and the fingers open (objects where the spec put them)."""
    qpos = model.qpos0.copy()
    for arm in ARMS:
        for name, value in zip(desc.arm_joints[arm], getattr(cfg.robot.home, arm)):
            qpos[model.jnt_qposadr[model.joint(name).id]] = value
        tool = desc.tools[arm]
        for name in tool.finger_joints:
            qpos[model.jnt_qposadr[model.joint(name).id]] = desc.joint(name).upper
    return qpos


def home_ctrl(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """Servo set points holding ``qpos`` (adhesion off)."""
    ctrl = np.zeros(model.nu)
    for i in range(model.nu):
        if model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT:
            ctrl[i] = qpos[model.jnt_qposadr[model.actuator_trnid[i, 0]]]
    return ctrl


@dataclass
class World:
    """A compiled world with its data at the home keyframe.

    ``objects`` maps each object's name to its :class:`~robot.objects.ObjectRecord`.
    """

    cfg: PgsConfig
    desc: RobotDescription
    spec: mujoco.MjSpec
    model: mujoco.MjModel
    data: mujoco.MjData
    objects: dict[str, ObjectRecord] = field(default_factory=dict)

    @classmethod
    def build(
        cls,
        cfg: PgsConfig,
        objects: Sequence[SceneObject] = (),
        spec: mujoco.MjSpec | None = None,
        desc: RobotDescription | None = None,
    ) -> "World":
        """Compile the world with ``objects`` (primitives or meshes, see ``robot.objects``) added as free bodies."""
        desc = desc or description_from_config(cfg)
        spec = spec or build_world_spec(cfg, desc)
        for obj in objects:
            add_object(spec, obj)
        model = spec.compile()
        qpos = home_qpos(model, cfg, desc)
        ctrl = home_ctrl(model, qpos)
        key = spec.key("home")
        key.qpos = qpos
        key.ctrl = ctrl
        model = spec.compile()
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
        mujoco.mj_forward(model, data)
        records = {
            o.name: ObjectRecord(o.name, body_name(o.name), o.porous, o.family, float(model.body(body_name(o.name)).mass[0]),
                                 index=i, scene_object=o)
            for i, o in enumerate(objects)
        }
        return cls(cfg, desc, spec, model, data, records)

    def reset(self) -> None:
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key("home").id)
        mujoco.mj_forward(self.model, self.data)

    def export(self, out_dir: str | Path) -> Path:
        """Write a standalone ``scene.xml`` that ``mujoco.MjModel.from_xml_path`` loads."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        path = out / "scene.xml"
        path.write_text(self.spec.to_xml())
        return path
