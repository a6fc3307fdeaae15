"""Config validation and the CLI skeleton: one clear line per bad input, non-zero exit."""

import pytest

from executive.cli import main
from executive.config import ConfigError, load_config


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


BAD_CONFIGS = [
    ("robot: {backend: ros}\n", "robot.backend: 'ros' is not valid (valid: mujoco, kinematic)"),
    ("robot: {bakend: mujoco}\n", "robot.bakend: unknown key (valid: backend, tools,"),
    ("robot: {tools: {left: hammer}}\n", "robot.tools.left: 'hammer' is not valid (valid: gripper, suction)"),
    ("robot: {gripper_force: 35}\n", "robot.gripper_force: must be in (0, 20] N"),
    ("world: {table: {size: [0.5]}}\n", "world.table.size: expected 2 values, got 1"),
    ("world: {table: {center: [0.0, 0.0]}}\n", "world.table.center: the table's far edge (x = 0.180 m) must lie at least 0.1 m beyond"),
    ("world: {camera: {fovy_deg: wide}}\n", "world.camera.fovy_deg: expected a number, got 'wide'"),
    ("planning: {planner: {name: Dijkstra}}\n", "planning.planner.name: 'Dijkstra' is not valid (valid: RRTConnect,"),
    ("planning: {ik: {solver: trac_ik}}\n", "planning.ik.solver: 'trac_ik' is not valid (valid: placo, pinocchio)"),
    ("robot: {home: {left: [0, 1]}}\n", "robot.home.left: needs 7 joint values, got 2"),
    ("network: {inference: {collision_pool: 0}}\n", "network.inference.collision_pool: must be in [1, 20], got 0"),
    ("network: {inference: {collision_check: maybe}}\n", "network.inference.collision_check:"),
    ("sensors: {}\n", "sensors: unknown key (valid: robot, world, sim, planning, limits"),  # later sections follow
    ("- just\n- a list\n", "expected a mapping of sections"),
    ("robot: {backend: [unclosed\n", "not valid YAML at line"),
]


@pytest.mark.parametrize("text,message", BAD_CONFIGS)
def test_bad_config_gives_one_line_and_exit_2(tmp_path, capsys, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    code, out, err = run(capsys, "config", "show", "--config", str(path))
    assert code == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pgs: error: ")
    assert message in lines[0]


def test_missing_config_file(capsys, tmp_path):
    code, _, err = run(capsys, "config", "show", "--config", str(tmp_path / "nope.yaml"))
    assert code == 2 and "cannot read config file" in err and len(err.strip().splitlines()) == 1


def test_partial_override_keeps_the_other_defaults(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("world: {camera: {resolution: [640, 480]}}\nrobot: {backend: kinematic}\n")
    cfg = load_config(path)
    default = load_config()
    assert cfg.world.camera.resolution == (640, 480) and cfg.robot.backend == "kinematic"
    assert cfg.world.camera.fovy_deg == default.world.camera.fovy_deg
    assert cfg.world.table == default.world.table


def test_config_is_immutable():
    cfg = load_config()
    with pytest.raises(AttributeError):
        cfg.robot.backend = "kinematic"  # type: ignore[misc]


def test_config_show_roundtrips(capsys, tmp_path):
    code, out, _ = run(capsys, "config", "show")
    assert code == 0
    path = tmp_path / "shown.yaml"
    path.write_text(out)
    assert load_config(path) == load_config()


def test_model_show_lists_every_joint_with_limits(capsys):
    code, out, _ = run(capsys, "model", "show")
    assert code == 0
    for arm in "lr":
        for ax in (1, 2, 7, 3, 4, 5, 6):
            assert f"yumi_joint_{ax}_{arm}" in out
    assert "-168.5" in out and "138.0" in out and "400" in out


def test_help_and_unknown_command(capsys):
    assert main([]) == 0
    with pytest.raises(SystemExit) as e:
        main(["teleport"])
    assert e.value.code == 2


def test_config_error_is_a_value_error():
    with pytest.raises(ConfigError):
        load_config(overrides={"sim": {"timestep": 1.0}})
