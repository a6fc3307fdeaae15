"""Grasp proposals: antipodal grasps on opposite faces with the right width, nothing wider than the
stroke, pens across their axis, fingers clear of neighbours and of the table; NMS."""

import numpy as np
import pytest

from perception.grasp_proposals import footprint_centres, gripper_in_collision, propose_grasps, whole_hand_free
from perception.nms import pose_nms
from perception.normals import estimate_normals
from perception.segmentation import euclidean_segmentation
from perception.suction_proposals import propose_suctions
from perception.tool_geometry import gripper_geometry, suction_geometry
from proposal_scenes import box, overhead, pen, ring, surface_observation

GEOM = gripper_geometry()


def grasps_for(cfg, obs, rng):
    p = cfg.proposals
    s = p.segmentation
    seg = euclidean_segmentation(obs.points, s.table_distance, s.table_fit_window, s.cluster_tolerance, s.min_cluster_points,
                                 obs.xyz_image, s.image_voxel, s.image_cluster_tolerance, s.side_merge_radius)
    if obs.normals is not None:
        normals = obs.normals
    else:
        normals = estimate_normals(obs.points, p.normals.k_neighbors, p.normals.max_radius, obs.viewpoint, seg.labels).normals
    g = propose_grasps(obs.points, normals, seg.labels, seg.table_normal, seg.table_offset, p.grasp, GEOM, rng,
                       obs.viewpoint, seg.dense_points, seg.dense_labels)
    return g, seg, normals


def tip_heights(g):
    corners = np.stack([GEOM.tip_corners(o) for o in g.width])
    return (np.einsum("nij,nkj->nki", g.T_world_tcp[:, :3, :3], corners) + g.T_world_tcp[:, None, :3, 3])[..., 2]


@pytest.mark.parametrize("view", ["overhead", "surface"])
def test_cube_gets_grasps_on_opposite_faces_with_its_width(cfg, rng, view):
    size, centre, yaw = 0.03, np.array([0.40, 0.05]), np.radians(22.5)  # faces along sampled closing angles
    mesh = box((size, size, size), xy=centre, yaw=yaw)
    obs = overhead([mesh]) if view == "overhead" else surface_observation([mesh], spacing=0.003)
    g, _, _ = grasps_for(cfg, obs, rng)
    assert len(g) >= 1
    faces = np.array([[np.cos(yaw), np.sin(yaw)], [-np.sin(yaw), np.cos(yaw)]])  # the face normals (+-)
    y_xy = g.T_world_tcp[:, :2, 1] / np.linalg.norm(g.T_world_tcp[:, :2, 1], axis=1, keepdims=True)
    aligned = np.max(np.abs(y_xy @ faces.T), axis=1) > np.cos(np.radians(3.0))
    assert aligned.any()
    best = np.flatnonzero(aligned)[0]
    tol = 0.0035 if view == "overhead" else 0.0015  # the overhead cloud samples the faces ~3 mm apart
    assert g.contact_width[best] == pytest.approx(size, abs=tol)
    assert size < g.width[best] <= GEOM.max_opening + 1e-12
    # The two contacts lie on opposite faces: half the size either side of the centre along the axis.
    axis = y_xy[best]
    proj = (g.contacts[best, :, :2] - centre) @ axis
    assert proj[0] == pytest.approx(-size / 2, abs=tol) and proj[1] == pytest.approx(size / 2, abs=tol)
    # The grasp sits on the cube and closes horizontally, fingertips below its top and above the table.
    assert np.linalg.norm(g.T_world_tcp[best, :2, 3] - centre) < size / 2
    assert abs(g.T_world_tcp[best, 2, 1]) < 0.2
    assert np.all(tip_heights(g) >= cfg.proposals.grasp.table_clearance - 1e-9)
    assert np.all(tip_heights(g)[best] < size)


@pytest.mark.parametrize("view", ["overhead", "surface"])
def test_box_wider_than_the_stroke_gets_no_grasp(cfg, rng, view):
    mesh = box((0.08, 0.06, 0.03), xy=(0.4, 0.0), yaw=0.2)
    obs = overhead([mesh]) if view == "overhead" else surface_observation([mesh], spacing=0.003)
    g, _, _ = grasps_for(cfg, obs, rng)
    assert len(g) == 0


def test_pen_gets_grasps_across_it_and_no_suction(cfg, rng):
    yaw, radius = 0.7, 0.005
    obs = overhead([pen(radius=radius, length=0.14, xy=(0.38, -0.1), yaw=yaw)])
    g, seg, normals = grasps_for(cfg, obs, rng)
    assert len(g) >= 1
    axis = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    assert np.all(np.abs(g.T_world_tcp[:, :3, 1] @ axis) < np.sin(np.radians(25.0)))  # closing across the pen
    assert np.all(np.abs(g.contact_width - 2 * radius) < 0.004)
    assert np.all(tip_heights(g) >= cfg.proposals.grasp.table_clearance - 1e-9)
    s, dense = propose_suctions(obs.points, normals, seg.labels, cfg.proposals.suction, suction_geometry(0.01), rng,
                                obs.xyz_image, obs.K, obs.T_world_camera, None, seg.dense_points, seg.dense_labels)
    assert len(s) == 0
    assert np.nanmax(dense[seg.labels >= 0]) <= cfg.proposals.suction.threshold


def test_a_thin_wire_lying_flat_is_grasped_over_its_whole_height(cfg, rng):
    """A 5 mm wire (a clip's) lying on the table: the pads can cover it only down to the table, and
    covering all of it is full support; it scores like a thicker pen (before, the pads' depth was
    measured against half the closing depth, 21 mm, and such wires got no grasp above min_score)."""
    def best(radius):
        g, _, _ = grasps_for(cfg, overhead([pen(radius=radius, length=0.06, xy=(0.38, -0.1), yaw=0.7)]), rng)
        assert len(g) >= 1
        assert np.all(tip_heights(g) >= cfg.proposals.grasp.table_clearance - 1e-9)
        assert np.all(tip_heights(g).min(axis=1) < radius)  # the pads reach below the wire's middle
        return float(g.score.max())

    wire, pen_ = best(0.0025), best(0.005)
    assert wire > 0.5 and wire > 0.8 * pen_


def test_fingers_do_not_enter_a_gap_too_narrow_for_them(cfg, rng):
    """Two cubes 12 mm apart along x: a finger (10.9 mm + clearance) cannot go between them, so no grasp
    closes along x; 45 mm apart, it can."""
    def along_x(gap):
        meshes = [box((0.03, 0.03, 0.03), xy=(0.40 - (0.015 + gap / 2), 0.0)), box((0.03, 0.03, 0.03), xy=(0.40 + (0.015 + gap / 2), 0.0))]
        g, _, _ = grasps_for(cfg, surface_observation(meshes, spacing=0.003), rng)
        return g, np.abs(g.T_world_tcp[:, 0, 1]) > 0.9

    narrow, narrow_x = along_x(0.012)
    wide, wide_x = along_x(0.045)
    assert len(narrow) > 0 and not narrow_x.any()
    assert wide_x.any()


def test_footprint_centre_of_a_ring_is_the_middle_of_its_hole_at_its_top():
    mesh = ring(0.012, 0.025, 0.01, xy=(0.38, -0.06))
    pts = mesh.sample(4000, return_index=False)
    labels = np.full(len(pts), 5)
    centres, ids = footprint_centres(pts, labels, np.array([0.0, 0.0, 1.0]), 0.0)
    assert list(ids) == [5]
    assert centres[0] == pytest.approx([0.38, -0.06, 0.01], abs=1e-3)


def test_a_small_ring_is_taken_whole_from_the_middle(cfg, rng):
    """A 43 mm ring with a 17 mm hole (no finger fits in it): the sample at its middle closes the pads
    on the whole ring, the hand centred on the hole."""
    obs = overhead([ring(0.0085, 0.0215, 0.008, xy=(0.40, 0.05))])
    g, _, _ = grasps_for(cfg, obs, rng)
    centred = np.linalg.norm(g.T_world_tcp[:, :2, 3] - [0.40, 0.05], axis=1) < 0.001
    assert centred.any()
    assert np.all(np.abs(g.contact_width[centred] - 0.043) < 0.003)
    assert np.all(g.width[centred] <= GEOM.max_opening + 1e-12)
    assert np.all(tip_heights(g) >= cfg.proposals.grasp.table_clearance - 1e-9)


def test_a_ring_wider_than_the_opening_is_taken_by_its_rim(cfg, rng):
    """A 63 mm ring (5 mm rim, 8 mm high): too wide for the 50 mm stroke, so the pads close across its
    rim, one finger in the hole. The far side of the hole lies beyond the finger: it is another part
    of the ring, not the contact's surface going on, so the contacts are rims with level normals."""
    r_in, r_out, centre = 0.0265, 0.0315, np.array([0.40, 0.05])
    obs = overhead([ring(r_in, r_out, 0.008, xy=tuple(centre))])
    g, _, _ = grasps_for(cfg, obs, rng)
    assert len(g) >= 3
    # Each closes across the rim: the hand's axis radial, contacts about the rim's width apart, one
    # inside the hole and one outside, the hand within the opening.
    mid = g.T_world_tcp[:, :2, 3] - centre
    radial = mid / np.linalg.norm(mid, axis=1, keepdims=True)
    y_xy = g.T_world_tcp[:, :2, 1] / np.linalg.norm(g.T_world_tcp[:, :2, 1], axis=1, keepdims=True)
    assert np.all(np.abs(np.sum(radial * y_xy, axis=1)) > np.cos(np.radians(25.0)))
    assert np.all(np.abs(np.linalg.norm(mid, axis=1) - 0.5 * (r_in + r_out)) < 0.004)
    assert np.all(g.contact_width < (r_out - r_in) + 0.006)
    assert np.all(g.width <= GEOM.max_opening + 1e-12)
    assert np.all(tip_heights(g) >= cfg.proposals.grasp.table_clearance - 1e-9)


def test_gripper_collision_test_sees_fingers_housing_and_sweep():
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # top-down, closing along world -y
    T[:3, 3] = [0.0, 0.0, 0.05]
    from scipy.spatial import cKDTree

    def hits(p):
        pts = np.asarray([p], dtype=float)
        return bool(gripper_in_collision(T[None], np.array([0.03]), cKDTree(pts), pts, GEOM, 0.05)[0])

    tip_z = 0.05 - GEOM.tip_z  # world z of the fingertips (TCP z points down)
    assert not hits([0.0, 0.0, tip_z + 0.01])  # between the pads: the object
    assert hits([0.0, 0.015 + 0.005, tip_z + 0.005])  # inside a finger
    assert not hits([0.0, 0.015 + GEOM.pad_thickness + 0.003, tip_z + 0.005])  # just outside it
    assert hits([0.0, 0.0, 0.05 - GEOM.palm_z + 0.02])  # in the housing
    assert hits([0.03, 0.0, 0.05 - GEOM.palm_z + GEOM.housing_height + 0.03])  # in the approach sweep above it
    assert not hits([0.0, 0.0, tip_z - 0.005])  # below the fingertips


def test_nms_removes_near_duplicates_and_keeps_distinct_grasps():
    def pose(x, yaw):
        c, s = np.cos(yaw), np.sin(yaw)
        T = np.eye(4)
        T[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ np.diag([1.0, -1.0, -1.0])
        T[:3, 3] = [x, 0.0, 0.02]
        return T

    T = np.stack([pose(0.0, 0.0), pose(0.01, np.radians(10)), pose(0.005, np.radians(-15)),  # near the first
                  pose(0.0, np.radians(60)),  # same place, turned 60 deg: distinct
                  pose(0.0, np.pi + np.radians(5)),  # a half turn: the same grasp with the fingers swapped
                  pose(0.08, 0.0)])  # 8 cm away: distinct
    scores = np.array([0.9, 0.8, 0.95, 0.7, 0.6, 0.5])
    keep = pose_nms(T, scores, 0.03, np.radians(30.0), symmetric_z=True)
    assert keep.tolist() == [2, 3, 5]
    keep_asym = pose_nms(T, scores, 0.03, np.radians(30.0), symmetric_z=False)
    assert keep_asym.tolist() == [2, 3, 4, 5]
    assert pose_nms(T, scores, 0.0, np.radians(30.0)).tolist() == list(np.argsort(-scores))


def test_whole_hand_test_drops_fingers_in_an_object_and_tips_under_the_table(cfg):
    """A 30 mm cube's surface samples (what a scorer that builds no hands itself tests them on): a
    top-down hand across it clears it opened to 40 mm and collides closed to 20 mm (a finger inside);
    a finger of another object between the pads collides; the same hand 5 mm lower has its tips under
    the table."""
    gcfg = cfg.proposals.grasp
    cube = box((0.03, 0.03, 0.03), xy=(0.40, 0.0))
    pts, _ = trimesh_samples(cube, 4000)
    labels = np.zeros(len(pts), np.int64)

    def hand(z):
        T = np.eye(4)
        T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # top-down (rpy [pi, 0, 0]): closing along world y
        T[:3, 3] = (0.40, 0.0, z)
        return T

    z_ok = 0.02 + GEOM.tip_z  # TCP z = approach (down): fingertips 10 mm below the cube's top, 20 mm above the table
    T = np.stack([hand(z_ok), hand(z_ok), hand(z_ok - 0.026)])
    free = whole_hand_free(T, np.array([0.04, 0.02, 0.04]), pts, np.array([0, 0, 1.0]), 0.0, gcfg, GEOM, labels, np.zeros(3, np.int64))
    assert free.tolist() == [True, False, False]
    # the cube labelled as another object than the grasp's: it now collides between the pads
    assert not whole_hand_free(T[:1], np.array([0.04]), pts, np.array([0, 0, 1.0]), 0.0, gcfg, GEOM, labels, np.ones(1, np.int64))[0]


def trimesh_samples(mesh, n):
    import trimesh

    p, face = trimesh.sample.sample_surface_even(mesh, n, seed=0)
    return np.asarray(p), mesh.face_normals[face]
