"""``pgs plan``: writes trajectory.json as INTERFACES.md says; unreachable targets and bad input exit 3 / 2
with one line naming the problem."""

import json

import numpy as np
import pytest

from executive.cli import main
from planning.synthetic_scene import box_clutter
from planning.trajectory import Trajectory
from replay import robot_contacts


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_plan_writes_trajectory_json(capsys, tmp_path, cfg):
    code, out, err = run(capsys, "plan", "--arm", "right", "--to", "0.40 -0.20 0.08 3.14159 0 0.3", "--out", tmp_path)
    assert code == 0, err
    data = json.loads((tmp_path / "trajectory.json").read_text())
    assert {"arm", "joint_names", "dt", "t", "q", "qd", "qdd", "planning_ms"} <= set(data)
    assert data["arm"] == "right" and data["joint_names"][2] == "yumi_joint_7_r"
    assert data["dt"] == pytest.approx(1 / cfg.sim.control_rate_hz)
    assert {"ik", "plan", "timing", "total"} <= set(data["planning_ms"])
    traj = Trajectory.load(tmp_path / "trajectory.json")
    assert len(traj) == len(data["t"]) > 2 and np.allclose(np.diff(traj.t), traj.dt)
    assert "wrote" in out and "trajectory.json" in out


def test_plan_with_a_cloud_and_an_approach(capsys, tmp_path, cfg):
    clutter = box_clutter(cfg, 10, np.random.default_rng(1))
    path = tmp_path / "cloud.npz"
    np.savez(path, points=clutter.cloud)
    code, _, err = run(capsys, "plan", "--arm", "left", "--to", "0.38 0.15 0.20 3.14159 0 0", "--cloud", path,
                       "--approach", "0.05", "--retimer", "ruckig", "--out", tmp_path / "out")
    assert code == 0, err
    assert (tmp_path / "out" / "trajectory.json").exists()


def test_unreachable_target_exits_3_with_stage_and_reason(capsys, tmp_path):
    code, out, err = run(capsys, "plan", "--arm", "right", "--to", "1.5 -0.9 0.05 3.14159 0 0", "--out", tmp_path)
    assert code == 3 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pgs: failed: ik: ") and "reach" in lines[0]
    assert not (tmp_path / "trajectory.json").exists()


@pytest.mark.parametrize("argv,message", [
    (["--to", "0.4 0.1 0.05"], "--to needs 6 numbers, got 3"),
    (["--to", "0.4 0.1 0.05 a b c"], "--to needs 6 numbers"),
    (["--to", "0.4 -0.2 0.05 3.14 0 0", "--from", "0,0,0"], "--from needs 7 numbers, got 3"),
    (["--to", "0.4 -0.2 0.05 3.14 0 0", "--from", "9,0,0,0,0,0,0"], "--from is outside the right arm's joint limits"),
    (["--to", "0.4 -0.2 0.05 3.14 0 0", "--cloud", "/nonexistent.npz"], "cannot read the cloud"),
])
def test_bad_input_exits_2_with_one_line(capsys, tmp_path, argv, message):
    code, _, err = run(capsys, "plan", "--arm", "right", *argv, "--out", tmp_path)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pgs: error: ") and message in lines[0]


SCENE = """objects:
  - {name: wall, shape: box, size: [0.05, 0.30, 0.25], pose: {xyz: [0.40, -0.10, 0.125], rpy: [0, 0, 0]}}
  - {name: cube, shape: box, size: [0.04, 0.04, 0.04], pose: {xyz: [0.40, -0.35, 0.02], rpy: [0, 0, 0]}}
settle: false
"""


def test_plan_avoids_what_the_sensor_sees_of_a_scene(capsys, tmp_path):
    """A tall wall between home and the target: planned without it the tool would cross it."""
    scene = tmp_path / "scene.yaml"
    scene.write_text(SCENE)
    to = "0.40 -0.35 0.06 3.14159 0 0"
    code, _, err = run(capsys, "plan", "--arm", "right", "--to", to, "--scene", scene, "--out", tmp_path / "a")
    assert code == 0, err
    traj = Trajectory.load(tmp_path / "a" / "trajectory.json")
    from executive.config import load_config
    from robot.scene import build_scene_world, load_scene

    world = build_scene_world(load_config(), load_scene(scene))
    assert robot_contacts(world, traj, ignore_bodies=["object_cube"]) == []
    # Negative control: planned on the empty table, the same motion goes through the wall.
    code, _, err = run(capsys, "plan", "--arm", "right", "--to", to, "--out", tmp_path / "blind")
    assert code == 0, err
    blind = Trajectory.load(tmp_path / "blind" / "trajectory.json")
    assert any("object_wall" in a + b for _, a, b in robot_contacts(world, blind))
    bad = tmp_path / "bad.yaml"
    bad.write_text("objects: [{name: a, shape: blob, size: [0.1], pose: {xyz: [0.4, 0, 0.05]}}]\n")
    code, _, err = run(capsys, "plan", "--arm", "right", "--to", to, "--scene", bad, "--out", tmp_path / "b")
    assert code == 2 and len(err.strip().splitlines()) == 1
