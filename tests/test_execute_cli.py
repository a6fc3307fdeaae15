"""``pgs execute``: a trajectory.json runs on the configured backend, the tracking error is printed,
``--video`` writes a playable MP4, bad input ends with one line and exit status 2."""

import json
import re

import imageio_ffmpeg
import pytest

from executive.cli import main
from motions import ptp, solve, top_down


@pytest.fixture(scope="module")
def trajectory_file(tmp_path_factory, robot_model, home_q, cfg):
    q = solve(robot_model, "right", top_down(0.40, -0.15, 0.12), home_q)
    traj = ptp(robot_model, "right", cfg.robot.home.right, q, 1.0 / cfg.sim.control_rate_hz)
    return traj.save(tmp_path_factory.mktemp("traj") / "trajectory.json")


@pytest.fixture(scope="module")
def short_trajectory_file(tmp_path_factory, robot_model, cfg):
    q1 = list(cfg.robot.home.left)
    q1[0] += 0.3
    traj = ptp(robot_model, "left", cfg.robot.home.left, q1, 1.0 / cfg.sim.control_rate_hz)
    return traj.save(tmp_path_factory.mktemp("short") / "trajectory.json")


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_execute_prints_the_tracking_error_on_mujoco(capsys, trajectory_file, tmp_path):
    code, out, err = run(capsys, "execute", "--trajectory", trajectory_file, "--out", tmp_path)
    assert code == 0, err
    m = re.search(r"tracking error at the TCP: max ([0-9.]+) mm", out)
    assert m and float(m.group(1)) < 1.0, out
    assert "backend mujoco, arm right: done" in out
    summary = json.loads((tmp_path / "execution.json").read_text())
    assert summary["backend"] == "mujoco" and summary["phase"] == "done" and summary["max_tcp_error_m"] < 0.001


def test_execute_backend_flag_and_config_switch_the_backend(capsys, trajectory_file, tmp_path):
    code, out, _ = run(capsys, "execute", "--trajectory", trajectory_file, "--backend", "kinematic")
    assert code == 0 and "backend kinematic, arm right: done" in out and "max 0.000 mm" in out
    cfg_file = tmp_path / "kin.yaml"
    cfg_file.write_text("robot: {backend: kinematic}\n")
    code, out, _ = run(capsys, "execute", "--trajectory", trajectory_file, "--config", cfg_file)
    assert code == 0 and "backend kinematic" in out


def test_execute_video_writes_an_mp4(capsys, short_trajectory_file, tmp_path):
    video = tmp_path / "motion.mp4"
    code, out, err = run(capsys, "execute", "--trajectory", short_trajectory_file, "--video", video,
                         "--video-size", "160x128")
    assert code == 0, err
    frames = imageio_ffmpeg.read_frames(str(video))
    meta = next(frames)
    n = sum(1 for _ in frames)
    assert tuple(meta["size"]) == (160, 128) and meta["fps"] == 30.0
    duration = json.loads(short_trajectory_file.read_text())["t"][-1]
    assert n >= int(30 * duration)  # the whole motion, in simulated real time
    assert f"wrote {video}" in out


@pytest.mark.parametrize("argv,message", [
    (["--backend", "ros"], "invalid choice: 'ros' (choose from 'mujoco', 'kinematic')"),
    (["--video", "motion.gif"], "must name an .mp4 file"),
    (["--video-size", "100x100"], "multiples of 16"),
])
def test_execute_bad_flags_exit_2(capsys, trajectory_file, argv, message):
    try:
        code = main(["execute", "--trajectory", str(trajectory_file), *argv])
    except SystemExit as e:  # argparse's own errors
        code = e.code
    assert code == 2
    assert message in capsys.readouterr().err


def test_execute_bad_files_give_one_line_and_exit_2(capsys, tmp_path, trajectory_file):
    bad = tmp_path / "bad.json"
    bad.write_text('{"arm": "right"}')
    for argv, message in (
        (["--trajectory", bad], "not a valid trajectory.json (trajectory file is missing joint_names"),
        (["--trajectory", tmp_path / "nope.json"], "cannot read trajectory file"),
        (["--trajectory", trajectory_file, "--scene", tmp_path / "nope.yaml"], "scene"),
    ):
        code, out, err = run(capsys, "execute", *argv)
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1 and lines[0].startswith("pgs: error: ") and message in lines[0], err
