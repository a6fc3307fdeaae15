"""The robot model: Pinocchio and MuJoCo agree, and both match the published kinematics and limits."""

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from robot.transforms import T_from_xyz_rpy, rotation_angle
from robot.world import World

ARMS = ("left", "right")


def _abb_to_physical(abb_deg):
    """ABB jointtarget order [ax1..ax6, ax7] -> physical order [ax1, ax2, ax7, ax3, ax4, ax5, ax6] [rad]."""
    a1, a2, a3, a4, a5, a6, a7 = np.radians(abb_deg)
    return np.array([a1, a2, a7, a3, a4, a5, a6])


@pytest.fixture(scope="module")
def world(cfg):
    return World.build(cfg)


def _random_q(robot_model, rng):
    q = robot_model.neutral()
    for arm in ARMS:
        lim = robot_model.limits(arm)
        q[robot_model.q_indices(arm)] = rng.uniform(lim.lower, lim.upper)
    lo, hi = robot_model.model.lowerPositionLimit, robot_model.model.upperPositionLimit
    fingers = [i for i in range(robot_model.nq) if i not in np.concatenate([robot_model.q_indices(a) for a in ARMS])]
    q[fingers] = rng.uniform(lo[fingers], hi[fingers])
    return q


def test_pinocchio_and_mujoco_fk_agree_for_every_link_and_tcp(world, robot_model, rng):
    m, d = world.model, world.data
    pin_names = [robot_model.model.names[i] for i in range(1, robot_model.model.njoints)]
    qadr = [m.jnt_qposadr[m.joint(n).id] for n in pin_names]
    bodies = [b.name for b in world.desc.links if b.inertial is not None or b.shapes]
    bodies = [b for b in bodies if b not in ("world",)]
    sites = [world.desc.tools[a].tcp_frame for a in ARMS]
    worst_p = worst_r = 0.0
    for _ in range(200):
        q = _random_q(robot_model, rng)
        d.qpos[:] = m.qpos0
        d.qpos[qadr] = q
        mujoco.mj_kinematics(m, d)
        frames = robot_model.fk_all(q)
        for name in bodies:
            b = m.body(name).id
            T = frames[name]
            worst_p = max(worst_p, np.linalg.norm(d.xpos[b] - T[:3, 3]))
            worst_r = max(worst_r, rotation_angle(d.xmat[b].reshape(3, 3).T @ T[:3, :3]))
        for name in sites:
            s = m.site(name).id
            T = frames[name]
            worst_p = max(worst_p, np.linalg.norm(d.site_xpos[s] - T[:3, 3]))
            worst_r = max(worst_r, rotation_angle(d.site_xmat[s].reshape(3, 3).T @ T[:3, :3]))
    assert worst_p < 1e-6 and worst_r < 1e-6, (worst_p, worst_r)


def test_link7_matches_chain_from_published_origins(robot_model, published, rng):
    """An independent chain of published joint origins, composed here with numpy."""
    chain = published["chain_origins"]
    for _ in range(50):
        for arm in ARMS:
            lim = robot_model.limits(arm)
            qa = rng.uniform(lim.lower, lim.upper)
            j1 = published["joint_1_origin"][arm]
            T = T_from_xyz_rpy([0, 0, published["body_height"]], [0, 0, 0]) @ T_from_xyz_rpy(j1["xyz"], j1["rpy"])
            for k in range(7):
                if k > 0:
                    T = T @ T_from_xyz_rpy(chain[k - 1]["xyz"], chain[k - 1]["rpy"])
                T = T @ T_from_xyz_rpy([0, 0, 0], [0, 0, qa[k]])
            ours = robot_model.fk(robot_model.compose({arm: qa}), f"yumi_link_7_{arm[0]}")
            assert np.linalg.norm(ours[:3, 3] - T[:3, 3]) < 1e-4
            assert rotation_angle(ours[:3, :3].T @ T[:3, :3]) < 1e-4


def test_flange_matches_abb_product_of_exponentials(robot_model, published, rng):
    """ABB's own arm model (main dimensions, POE form) gives the same tool0 to 0.1 mm."""
    poe = published["abb_poe"]
    H, P = np.array(poe["axes"], float), np.array(poe["offsets"], float)
    for arm in ARMS:
        base = poe["arm_base_in_yumi_body"][arm]
        Rb, ob = np.array(base["rotation_cols"]).T, np.array(base["origin"]) + [0, 0, published["body_height"]]
        for _ in range(50):
            lim = robot_model.limits(arm)
            qa = rng.uniform(lim.lower, lim.upper)
            R, p = np.eye(3), P[0].copy()
            for i in range(7):
                R = R @ Rotation.from_rotvec(H[i] * qa[i]).as_matrix()
                p = p + R @ P[i + 1]
            R = R @ Rotation.from_euler("y", np.pi / 2).as_matrix()
            ours = robot_model.fk(robot_model.compose({arm: qa}), f"flange_{arm[0]}")
            assert np.linalg.norm(ours[:3, 3] - (Rb @ p + ob)) < 1e-4
            assert rotation_angle(ours[:3, :3].T @ (Rb @ R)) < 1e-4


def test_reference_flange_positions(robot_model, published):
    for ref in published["reference_flange"]:
        arm = ref["arm"]
        T = robot_model.fk(robot_model.compose({arm: _abb_to_physical(ref["abb_deg"])}), f"flange_{arm[0]}")
        expected = np.array(ref["xyz"]) + [0, 0, published["body_height"]]
        assert np.linalg.norm(T[:3, 3] - expected) < 2e-5


def test_joint_limits_equal_the_datasheet(desc, robot_model, published, world):
    for arm in ARMS:
        lim = robot_model.limits(arm)
        for k, name in enumerate(desc.arm_joints[arm]):
            sheet = published["datasheet_axes"][desc.joint(name).abb_axis]
            assert np.degrees([lim.lower[k], lim.upper[k]]) == pytest.approx(sheet["range_deg"], abs=1e-6)
            assert np.degrees(lim.velocity[k]) == pytest.approx(sheet["speed_deg_s"], abs=1e-6)
            # MuJoCo's joint ranges are the same numbers.
            assert world.model.joint(name).range == pytest.approx([lim.lower[k], lim.upper[k]])
    # Pinocchio's model carries them too.
    assert robot_model.model.upperPositionLimit[robot_model.q_indices("left")] == pytest.approx(robot_model.limits("left").upper, abs=1e-9)


def test_joint_order_is_physical(desc):
    for arm in ARMS:
        assert [desc.joint(n).abb_axis for n in desc.arm_joints[arm]] == [1, 2, 7, 3, 4, 5, 6]
        assert desc.arm_joints[arm][2] == f"yumi_joint_7_{arm[0]}"


def test_total_mass_and_tools(desc):
    assert desc.total_mass == pytest.approx(38.0, abs=0.5)
    grip, cup = desc.tools["right"], desc.tools["left"]
    assert grip.kind == "gripper" and grip.max_opening == pytest.approx(0.050) and grip.max_force <= 20.0
    assert np.linalg.norm(grip.T_flange_tcp[:3, 3]) == pytest.approx(0.1142)
    assert cup.kind == "suction" and cup.cup_radius == pytest.approx(0.010)


def test_tcp_frames_follow_the_interface_conventions(robot_model, home_q, desc):
    """Gripper TCP: y is the closing direction (the finger axis); both TCPs: z leaves the flange."""
    frames = robot_model.fk_all(home_q)
    T_tcp, T_fl = frames["tcp_r"], frames["flange_r"]
    assert T_tcp[:3, 2] @ T_fl[:3, 2] == pytest.approx(1.0)
    q_open = home_q.copy()
    for name in desc.tools["right"].finger_joints:
        q_open[robot_model.model.idx_qs[robot_model.model.getJointId(name)]] = 0.02
    opened = robot_model.fk_all(q_open)
    for finger in ("gripper_r_finger_a", "gripper_r_finger_b"):
        motion = opened[finger][:3, 3] - frames[finger][:3, 3]
        assert np.linalg.norm(motion) == pytest.approx(0.02)
        assert abs(motion @ T_tcp[:3, 1]) == pytest.approx(0.02, abs=1e-9)
    assert np.linalg.norm(frames["tcp_l"][:3, 3] - frames["flange_l"][:3, 3]) == pytest.approx(0.130)


def test_swapped_tools_by_config(cfg):
    from executive.config import load_config
    from robot.world import description_from_config

    swapped = load_config(overrides={"robot": {"tools": {"left": "gripper", "right": "suction"}}})
    desc = description_from_config(swapped)
    assert desc.tools["left"].kind == "gripper" and desc.tools["right"].kind == "suction"
    w = World.build(swapped)
    assert w.model.actuator("adhesion_suction_r_cup").id >= 0
    assert w.model.joint("gripper_l_joint_a").id >= 0
