"""Scene files: valid files load (primitives and meshes), malformed ones fail with one line naming
the entry and the problem, in the library and through `pgs scene` (exit 2)."""

import copy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml

from executive.config import CLEARING_NEAR_X
from executive.cli import main
from robot.meshes import load_mesh_file
from robot.scene import SceneError, load_scene, save_scene

ROOT = Path(__file__).resolve().parents[1]

BASE = {
    "objects": [
        {"name": "box_1", "shape": "box", "size": [0.12, 0.08, 0.03], "mass": 0.12, "friction": 0.8,
         "pose": {"xyz": [0.45, -0.30, 0.015], "rpy": [0, 0, 0.3]}},
        {"name": "can_1", "shape": "cylinder", "size": [0.02, 0.08], "porous": False,
         "pose": {"xyz": [0.30, 0.10, 0.04], "quat": [1, 0, 0, 0]}},
    ],
    "settle": True,
}


def write(tmp_path: Path, data, name="scene.yaml") -> Path:
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return p


def entry_mutation(**changes):
    def f(d):
        e = d["objects"][0]
        for k, v in changes.items():
            if v is None:
                e.pop(k, None)
            else:
                e[k] = v
        return d
    return f


CASES = {
    "unknown key": (entry_mutation(colour="red"), ["objects[0] 'box_1'", "unknown key 'colour'"]),
    "missing key": (entry_mutation(pose=None), ["objects[0] 'box_1'", "missing key 'pose'"]),
    "missing size": (entry_mutation(size=None), ["objects[0] 'box_1'", "missing key 'size'"]),
    "bad size count": (entry_mutation(size=[0.1, 0.1]), ["objects[0] 'box_1'", "bad size", "box needs 3 numbers"]),
    "bad size negative": (entry_mutation(size=[0.1, -0.1, 0.03]), ["objects[0] 'box_1'", "bad size"]),
    "bad shape": (entry_mutation(shape="pyramid"), ["objects[0] 'box_1'", "bad shape 'pyramid'", "valid: box"]),
    "duplicate name": (lambda d: (d["objects"][1].update(name="box_1"), d)[1], ["objects[1] 'box_1'", "duplicate name"]),
    "off the table": (entry_mutation(pose={"xyz": [1.5, 0.0, 0.02]}), ["objects[0] 'box_1'", "off the table"]),
    "below the table": (entry_mutation(pose={"xyz": [0.4, 0.0, -0.2]}), ["objects[0] 'box_1'", "off the table"]),
    "unreadable mesh": (entry_mutation(shape="mesh", size=None, mesh="objs/missing.obj"),
                        ["objects[0] 'box_1'", "unreadable mesh 'objs/missing.obj'", "file not found"]),
    "mesh without file": (entry_mutation(shape="mesh", size=None), ["objects[0] 'box_1'", "missing key 'mesh'"]),
    "bad pose": (entry_mutation(pose={"xyz": [0.4, 0.0]}), ["objects[0] 'box_1'", "pose: xyz needs 3 numbers"]),
    "bad mass": (entry_mutation(mass=-1.0), ["objects[0] 'box_1'", "bad mass"]),
    "unknown top key": (lambda d: (d.update(lights=1), d)[1], ["unknown key 'lights'", "valid: objects, table, settle"]),
    "no objects": (lambda d: (d.pop("objects"), d)[1], ["missing key 'objects'"]),
    "bad table": (lambda d: (d.update(table={"size": [0.7]}), d)[1], ["table: size needs 2 numbers"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_malformed_scene_gives_one_line_naming_entry_and_problem(tmp_path, case, capsys):
    mutate, expected = CASES[case]
    path = write(tmp_path, mutate(copy.deepcopy(BASE)))
    with pytest.raises(SceneError) as err:
        load_scene(path)
    msg = str(err.value)
    assert "\n" not in msg and str(path) in msg
    for piece in expected:
        assert piece in msg, (piece, msg)
    # The same through the CLI: one line on stderr, exit status 2, nothing written.
    out = tmp_path / "out"
    assert main(["scene", "--scene", str(path), "--out", str(out)]) == 2
    err_lines = capsys.readouterr().err.strip().splitlines()
    assert len(err_lines) == 1 and err_lines[0].startswith("pgs: error: ") and expected[-1] in err_lines[0]
    assert not out.exists()


def test_not_yaml_and_unreadable_garbage_mesh(tmp_path):
    with pytest.raises(SceneError, match="not valid YAML at line"):
        load_scene(write(tmp_path, "objects: [\n  - {name: a\n"))
    (tmp_path / "junk.obj").write_text("this is not a mesh\n")
    data = entry_mutation(shape="mesh", size=None, mesh="junk.obj")(copy.deepcopy(BASE))
    with pytest.raises(SceneError, match=r"objects\[0\] 'box_1': unreadable mesh 'junk.obj'"):
        load_scene(write(tmp_path, data))
    with pytest.raises(SceneError, match="cannot read scene file"):
        load_scene(tmp_path / "nope.yaml")


def test_cli_exit_status_in_a_fresh_process(tmp_path):
    path = write(tmp_path, CASES["off the table"][0](copy.deepcopy(BASE)))
    r = subprocess.run([sys.executable, "-m", "executive.cli", "scene", "--scene", str(path), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("pgs: error: ") and "off the table" in r.stderr


def test_valid_scene_loads_with_both_pose_forms(tmp_path):
    scene = load_scene(write(tmp_path, BASE))
    assert [o.name for o in scene.objects] == ["box_1", "can_1"] and scene.settle
    box, can = scene.objects
    assert box.size == (0.12, 0.08, 0.03) and box.mass == 0.12 and can.mass is None
    np.testing.assert_allclose(box.T_world_object[:3, 3], [0.45, -0.30, 0.015])
    np.testing.assert_allclose(box.T_world_object[:3, :3] @ [1, 0, 0], [np.cos(0.3), np.sin(0.3), 0], atol=1e-12)
    np.testing.assert_allclose(can.T_world_object[:3, :3], np.eye(3))
    np.testing.assert_allclose(can.T_world_object[:3, 3], [0.30, 0.10, 0.04])
    assert scene.table is None


def test_scene_table_is_used_for_the_off_table_check(tmp_path):
    data = copy.deepcopy(BASE)
    data["table"] = {"size": [1.0, 1.4], "center": [0.7, 0.0]}
    data["objects"][0]["pose"] = {"xyz": [1.1, 0.0, 0.015]}  # off the shipped table, on this one
    scene = load_scene(write(tmp_path, data))
    assert scene.table.size == (1.0, 1.4) and scene.table.center == (0.7, 0.0)


def test_a_table_the_robot_stands_on_is_cleared_from_the_toe_plate_on(tmp_path):
    """INTERFACES.md's example table (0.7 x 1.4 m about x = 0.45) reaches under the robot (near edge
    x = 0.10): it loads as given, and its clearing area starts in front of the toe plate."""
    data = copy.deepcopy(BASE)
    data["table"] = {"size": [0.7, 1.4], "center": [0.45, 0.0]}
    scene = load_scene(write(tmp_path, data))
    assert scene.table.size == (0.7, 1.4) and scene.table.center == (0.45, 0.0)
    assert scene.table.x_range == pytest.approx((CLEARING_NEAR_X, 0.80)) and scene.table.y_range == pytest.approx((-0.7, 0.7))
    data["objects"][0]["pose"] = {"xyz": [0.12, 0.0, 0.015]}  # on the table, but on the robot's toe plate
    with pytest.raises(SceneError, match=r"box_1.*off the table.*outside x \[0.140"):
        load_scene(write(tmp_path, data))
    data["table"] = {"size": [0.2, 1.4], "center": [0.12, 0.0]}  # ends 8 cm in front of the robot
    with pytest.raises(SceneError, match="far edge .* at least 0.1 m beyond the robot's toe plate") as e:
        load_scene(write(tmp_path, data))
    assert "\n" not in str(e.value)


def test_mesh_entries_relative_to_the_file_hull_and_coacd(tmp_path, monkeypatch):
    monkeypatch.setenv("PGS_CACHE_DIR", str(tmp_path / "cache"))
    (tmp_path / "objs").mkdir()
    # An L-shaped bracket in millimetres (an extruded L): concave, so one hull would fill the corner.
    outline = np.array([[0, 0], [60, 0], [60, 10], [10, 10], [10, 50], [0, 50]], float)
    bracket = trimesh.creation.extrude_triangulation(outline, np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]]), 20.0)
    assert bracket.is_watertight
    bracket.export(tmp_path / "objs" / "bracket.stl")
    trimesh.creation.box([20, 30, 40]).export(tmp_path / "objs" / "brick.obj")
    from robot.meshes import write_obj

    write_obj([trimesh.creation.box([30, 30, 10]), trimesh.creation.box([10, 10, 30])], tmp_path / "objs" / "tee.obj")
    data = {"objects": [
        {"name": "bracket", "shape": "mesh", "mesh": "objs/bracket.stl", "scale": 0.001,
         "pose": {"xyz": [0.3, 0.0, 0.0]}},
        {"name": "brick", "shape": "mesh", "mesh": "objs/brick.obj", "scale": 0.001, "collision": "hull",
         "pose": {"xyz": [0.4, 0.2, 0.02]}},
        {"name": "tee", "shape": "mesh", "mesh": "objs/tee.obj", "scale": 0.001, "collision": "parts",
         "pose": {"xyz": [0.4, -0.2, 0.02]}},
    ]}
    scene = load_scene(write(tmp_path, data))
    bracket_obj, brick, tee = scene.objects
    assert len(tee.geometry.parts) == 2 and tee.geometry.parts_are_surface
    np.testing.assert_allclose(tee.size, [0.03, 0.03, 0.03], atol=1e-9)
    np.testing.assert_allclose(brick.size, [0.02, 0.03, 0.04], atol=1e-9)
    assert len(brick.geometry.parts) == 1 and not brick.geometry.parts_are_surface
    parts = bracket_obj.geometry.parts
    assert len(parts) >= 2, "the concave bracket needs more than one convex part"
    assert all(p.is_convex and p.is_watertight for p in parts)
    # The parts cover the bracket and do not fill its inner corner (a hull would add 50 x 40 x 20 mm).
    true_volume = (60 * 10 + 10 * 40) * 20 * 1e-9
    assert true_volume * 0.9 < sum(p.volume for p in parts) < true_volume * 1.25
    # A second load hits the cache (same parts).
    again = load_mesh_file(tmp_path / "objs" / "bracket.stl", 0.001, "coacd")
    assert [len(p.vertices) for p in again.parts] == [len(p.vertices) for p in parts]
    assert list((tmp_path / "cache" / "coacd").glob("*.npz"))
    # Writing copies the files beside the new scene, and that scene loads again elsewhere.
    out = save_scene(scene, tmp_path / "copy" / "scene.yaml")
    again = load_scene(out)
    assert [o.mesh.name for o in again.objects] == ["bracket.stl", "brick.obj", "tee.obj"]
    for a, b in zip(scene.objects, again.objects):
        np.testing.assert_allclose(b.geometry.extents, a.geometry.extents, atol=1e-9)


def test_scene_and_sensor_config_are_validated():
    from executive.config import ConfigError, load_config

    with pytest.raises(ConfigError, match=r"^scene\.reach_radius: must be in \[0\.1, 1\.5\] m, got 5\.0$"):
        load_config(overrides={"scene": {"reach_radius": 5.0}})
    with pytest.raises(ConfigError, match=r"^sensor\.crop_z: needs \[z_min, z_max\]"):
        load_config(overrides={"sensor": {"crop_z": [0.3, 0.0]}})
    with pytest.raises(ConfigError, match=r"^scene\.settle\.timestep: must be in"):
        load_config(overrides={"scene": {"settle": {"timestep": 1.0}}})
