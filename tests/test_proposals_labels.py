"""Dense training labels from meshes: antipodal, collision-filtered grasps and seal-score suctions,
projected onto the visible cloud."""

import numpy as np
import pytest
import trimesh

from perception.labels import grasp_labels, mesh_antipodal_grasps, place_meshes, suction_labels
from perception.tool_geometry import gripper_geometry, suction_geometry
from proposal_scenes import overhead

GEOM = gripper_geometry()
CUP = suction_geometry(0.01)


def on_table(mesh, xy, z, yaw=0.0, lying=False):
    T = trimesh.transformations.rotation_matrix(yaw, [0, 0, 1])
    if lying:
        T = T @ trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0])
    T[:3, 3] = [xy[0], xy[1], z]
    return mesh, T


def scene(*items):
    meshes, poses = zip(*items)
    obs = overhead(place_meshes(meshes, poses))
    return list(meshes), list(poses), obs, np.where(obs.point_seg >= 2, obs.point_seg - 2, -1)


@pytest.fixture(scope="module")
def three(cfg):
    """A 30 mm cube, a pen lying flat, and a box wider than the stroke."""
    return scene(on_table(trimesh.creation.box(extents=(0.03, 0.03, 0.03)), (0.40, 0.00), 0.015),
                 on_table(trimesh.creation.cylinder(radius=0.005, height=0.14, sections=32), (0.40, 0.15), 0.005, lying=True),
                 on_table(trimesh.creation.box(extents=(0.08, 0.06, 0.03)), (0.35, -0.15), 0.015))


def test_grasp_labels_are_antipodal_collision_free_and_on_the_right_objects(cfg, three):
    meshes, poses, obs, obj = three
    gl = grasp_labels(meshes, poses, obs.points, obj, cfg.proposals, GEOM, np.random.default_rng(1))
    g = gl.grasps
    assert set(np.unique(g.instance).tolist()) == {0, 1}  # nothing on the box wider than 50 mm
    assert np.all((g.score > 0) & (g.score <= 1)) and np.all(g.width <= GEOM.max_opening + 1e-12)
    cube = g.instance == 0
    assert np.allclose(g.contact_width[cube], 0.03, atol=1e-6)  # the faces, exactly (meshes)
    assert np.all((g.contact_width[~cube] > 0.009) & (g.contact_width[~cube] <= 0.01 + 1e-9))  # across the 32-sided pen
    R = g.T_world_tcp[:, :3, :3]
    assert np.allclose(np.einsum("nji,njk->nik", R, R), np.eye(3), atol=1e-9) and np.allclose(np.linalg.det(R), 1.0)
    # Closing along the contact line; fingertips above the table.
    line = g.contacts[:, 1] - g.contacts[:, 0]
    assert np.allclose(np.cross(line, R[:, :, 1]), 0.0, atol=1e-9)
    tips = np.einsum("nij,nkj->nki", R, np.stack([GEOM.tip_corners(o) for o in g.width])) + g.T_world_tcp[:, None, :3, 3]
    assert tips[..., 2].min() >= cfg.proposals.grasp.table_clearance - 1e-9
    # Projected: labelled visible points lie within the label radius of a contact of their own object.
    pos = np.flatnonzero(gl.score > 0)
    assert len(pos) > 10 and set(obj[pos].tolist()) == {0, 1}
    assert np.all(np.isnan(gl.width[gl.score == 0]))
    for i in pos[:50]:
        d = np.linalg.norm(g.contacts[g.instance == obj[i]].reshape(-1, 3) - obs.points[i], axis=1)
        assert d.min() <= cfg.proposals.labels.label_radius + 1e-9


def test_grasp_labels_are_filtered_by_the_clutter(cfg):
    """A cube 8 mm from a wall-like box: no grasp closes across the gap (no room for a finger)."""
    meshes, poses, obs, obj = scene(on_table(trimesh.creation.box(extents=(0.03, 0.03, 0.03)), (0.40, 0.00), 0.015),
                                    on_table(trimesh.creation.box(extents=(0.02, 0.10, 0.06)), (0.40 + 0.015 + 0.008 + 0.01, 0.0), 0.03))
    gl = grasp_labels(meshes, poses, obs.points, obj, cfg.proposals, GEOM, np.random.default_rng(2))
    cube = gl.grasps.take(np.flatnonzero(gl.grasps.instance == 0))
    assert len(cube) > 0
    across = np.abs(cube.T_world_tcp[:, 0, 1]) > 0.9  # closing along world x, into the gap
    assert not across.any()
    # Alone, the cube has such grasps.
    alone = mesh_antipodal_grasps(place_meshes(meshes[:1], poses[:1])[0], 0, cfg.proposals, GEOM, np.random.default_rng(2))
    assert (np.abs(alone.T_world_tcp[:, 0, 1]) > 0.9).any()


def test_suction_labels_seal_on_flat_faces_not_on_edges_pens_or_porous(cfg, three):
    meshes, poses, obs, obj = three
    sl = suction_labels(meshes, poses, obs.points, obj, cfg.proposals, CUP, np.random.default_rng(3))
    top = obs.points[:, 2] > 0.0299
    box_top = (obj == 2) & top
    centre = box_top & (np.abs(obs.points[:, 0] - 0.35) < 0.025) & (np.abs(obs.points[:, 1] + 0.15) < 0.015)
    edge = box_top & ((np.abs(obs.points[:, 0] - 0.35) > 0.036) | (np.abs(obs.points[:, 1] + 0.15) > 0.026))
    assert centre.sum() > 10 and edge.sum() > 5
    assert np.all(sl.positive[centre]) and np.all(sl.score[centre] > 0.99)
    assert np.all(sl.score[edge] == 0.0)  # the rim hangs over the edge
    assert not sl.positive[obj == 1].any()  # a pen narrower than the cup
    assert np.allclose(sl.approach[centre], [0.0, 0.0, -1.0])
    porous = suction_labels(meshes, poses, obs.points, obj, cfg.proposals, CUP, np.random.default_rng(3), porous=[False, False, True])
    assert not porous.positive[obj == 2].any() and porous.positive[obj == 0].sum() == sl.positive[obj == 0].sum()
