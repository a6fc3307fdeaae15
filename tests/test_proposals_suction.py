"""Suction proposals: the seal score's geometric truths (flat, edge, hole, gap, curvature, tilt), the
Normal-STD baseline and the cup collision test."""

import dataclasses

import numpy as np
import pytest
from scipy.spatial import cKDTree

from perception.geometry import frames_from_axes, orthonormal_basis
from perception.suction_proposals import (
    cup_in_collision,
    normal_std_scores,
    project_ring_cloud,
    propose_suctions,
    ring_projector,
    seal_scores,
)
from perception.tool_geometry import suction_geometry
from proposal_scenes import box, overhead

DOWN = np.array([0.0, 0.0, -1.0])
R_CUP = 0.010


@pytest.fixture(scope="module")
def scfg(cfg):
    return cfg.proposals.suction


def grid(half=0.03, step=0.001, z=0.02):
    xs = np.arange(-half, half + 1e-9, step)
    g = np.stack(np.meshgrid(xs, xs), -1).reshape(-1, 2)
    return np.column_stack([g, np.full(len(g), z)])


def seal_at(points, centre, approach, scfg, labels=None):
    tree = cKDTree(points)
    lab = np.zeros(len(points), dtype=int) if labels is None else labels
    proj = lambda c, a, cl, r, n: project_ring_cloud(tree, points, lab, c, a, cl, r, n, 0.0015, scfg.ring_max_depth)  # noqa: E731
    i = int(np.argmin(np.linalg.norm(points - centre, axis=1)))
    return seal_scores(proj, points[i:i + 1], np.asarray(approach, float)[None], lab[i:i + 1], R_CUP, scfg)


def test_seal_is_one_on_a_flat_patch(scfg):
    r = seal_at(grid(), [0, 0, 0.02], DOWN, scfg)
    assert r.complete[0]
    assert r.sigma[0] < 1e-6
    assert r.score[0] == pytest.approx(1.0, abs=1e-6)


def test_seal_is_zero_where_the_rim_hangs_over_an_edge(scfg):
    pts = grid()
    inside = seal_at(pts, [0.03 - 0.013, 0, 0.02], DOWN, scfg)  # rim 3 mm inside the edge
    over = seal_at(pts, [0.03 - 0.006, 0, 0.02], DOWN, scfg)  # rim 4 mm beyond the edge
    assert inside.score[0] > 0.99
    assert not over.complete[0] and over.score[0] == 0.0


def test_seal_is_lower_near_a_box_edge_than_at_its_centre(cfg, scfg):
    """On a rendered box (the overhead sensor's view) the score falls toward the edges of the face."""
    obs = overhead([box((0.08, 0.06, 0.03), xy=(0.4, 0.0))])
    pts = obs.points
    labels = np.where(obs.point_seg >= 2, 0, -1)
    tree = cKDTree(pts)
    proj = ring_projector(pts, labels, tree, scfg, obs.xyz_image, obs.K, obs.T_world_camera)
    on_top = np.flatnonzero((labels == 0) & (pts[:, 2] > 0.029))
    r = seal_scores(proj, pts[on_top], np.tile(DOWN, (len(on_top), 1)), labels[on_top], R_CUP, scfg)
    # Distance of each top point to the nearest edge of the 80 x 60 mm face.
    edge = np.minimum(0.04 - np.abs(pts[on_top, 0] - 0.4), 0.03 - np.abs(pts[on_top, 1]))
    centre, rim = r.score[edge > 0.016], r.score[edge < 0.007]
    assert len(centre) > 10 and len(rim) > 10
    assert np.median(centre) > 0.95
    assert np.all(rim == 0.0)


def test_seal_is_zero_across_a_hole_under_the_rim(scfg):
    pts = grid()
    hole_centre = np.array([0.010, 0.0])  # on the rim of a cup at the origin
    holed = pts[np.linalg.norm(pts[:, :2] - hole_centre, axis=1) > 0.003]
    assert seal_at(holed, [0, 0, 0.02], DOWN, scfg).score[0] == 0.0
    assert seal_at(holed, [-0.02, 0.0, 0.02], DOWN, scfg).score[0] > 0.99  # the hole away from the rim


def test_seal_is_zero_across_a_hole_inside_the_cup(scfg):
    pts = grid()
    holed = pts[np.linalg.norm(pts[:, :2] - [0.005, 0.0], axis=1) > 0.003]  # a through hole under the cup
    assert seal_at(holed, [0, 0, 0.02], DOWN, scfg).score[0] == 0.0
    no_interior = dataclasses.replace(scfg, interior_ring=False)
    assert seal_at(holed, [0, 0, 0.02], DOWN, no_interior).score[0] > 0.99  # only the interior ring sees it


def test_seal_is_zero_across_a_gap_between_two_plates(scfg):
    pts = grid()
    gapped = pts[np.abs(pts[:, 0] - 0.004) > 0.003]  # a 6 mm slot through the patch, crossing the ring
    assert seal_at(gapped, [0, 0.0, 0.02], DOWN, scfg).score[0] == 0.0


def cylinder(R, half_length=0.03, step=0.0005):
    """Points on the top of a cylinder of radius ``R`` along x, its top line at z = R."""
    ang = np.arange(-0.9, 0.9, step / R)
    xs = np.arange(-half_length, half_length, step)
    A, X = np.meshgrid(ang, xs)
    return np.column_stack([X.ravel(), R * np.sin(A.ravel()), R * np.cos(A.ravel())])


@pytest.mark.parametrize("R", [0.03, 0.10])
def test_seal_on_a_cylinder_matches_the_plane_fit_residual_and_the_rim_warp(scfg, R):
    """sigma and warp of a rim on a cylinder as the geometry gives them; the score is the paper's
    formula where the rim bends less than ring_max_warp (R = 10 cm) and 0 where it bends more (3 cm)."""
    r = seal_at(cylinder(R), [0, 0, R], DOWN, scfg)
    sigma_expected = R_CUP**2 / (4 * R * np.sqrt(2))  # residual of r^2 cos^2(phi) / 2R after the plane fit
    warp_expected = R_CUP**2 / (4 * R)  # the saddle's amplitude on the rim
    assert r.complete[0]
    assert r.sigma[0] == pytest.approx(sigma_expected, rel=0.1)
    assert r.warp[0] == pytest.approx(warp_expected, rel=0.1)
    if warp_expected <= scfg.ring_max_warp:
        assert r.score[0] == pytest.approx(np.exp(-scfg.b * r.sigma[0]) * r.cos[0], rel=1e-9)
        assert r.score[0] < seal_at(grid(), [0, 0, 0.02], DOWN, scfg).score[0]
    else:
        assert r.score[0] == 0.0


def test_rim_on_a_sphere_is_planar_and_below_the_crown(scfg):
    """A sphere bends a rim into a smaller circle, still planar: no warp (a cup seals on a ball); the
    rim lies below the crown by the sagitta."""
    R = 0.03
    g = grid(half=0.02, step=0.0005)[:, :2]
    pts = np.column_stack([g, np.sqrt(R**2 - np.sum(g**2, axis=1))])
    r = seal_at(pts, [0, 0, R], DOWN, scfg)
    assert r.complete[0]
    assert r.warp[0] < 2e-5
    assert r.score[0] > 0.9
    # The lip meets the ball below its crown: the cup face goes there (1.7 mm down for R = 3 cm; the
    # cloud projection averages a ray's nearest points, which lean toward the crown).
    assert r.rim_depth[0] == pytest.approx(R - np.sqrt(R**2 - R_CUP**2), rel=0.15)
    assert seal_at(grid(), [0, 0, 0.02], DOWN, scfg).rim_depth[0] == pytest.approx(0.0, abs=1e-9)


def noisy_flat_seals(scfg, rng, n=20):
    """Seal results at the centre of a flat patch with the sensor's 0.5 mm depth noise, n draws."""
    pts = grid(step=0.0014)
    return [seal_at(pts + np.column_stack([np.zeros((len(pts), 2)), rng.normal(0.0, 0.0005, len(pts))]), [0, 0, 0.02], DOWN, scfg)
            for _ in range(n)]


def test_rim_warp_on_a_noisy_plane_stays_below_the_limit(scfg, rng):
    """The sensor's 0.5 mm depth noise: the fitted saddle of a flat patch stays well under ring_max_warp."""
    assert np.median([r.warp[0] for r in noisy_flat_seals(scfg, rng)]) < 0.4 * scfg.ring_max_warp


def test_a_wire_lying_under_the_rim_breaks_the_seal(scfg, rng):
    """A 3 mm wire (a paper clip) across a flat top, under the rim: the ring is complete and nearly
    planar by its RMS, but two rim points stand ~3 mm proud, beyond ring_max_bump: no seal. The same
    patch with the sensor's 0.5 mm noise and no wire keeps its seal."""
    r_wire, x_wire = 0.0015, 0.007  # the wire runs along y, crossing the 10 mm ring twice
    pts = grid()
    on = np.abs(pts[:, 0] - x_wire) < r_wire
    pts[on, 2] += r_wire + np.sqrt(r_wire**2 - (pts[on, 0] - x_wire) ** 2)  # its top half, seen from above
    wired = seal_at(pts, [0, 0, 0.02], DOWN, scfg)
    assert wired.complete[0] and wired.warp[0] <= scfg.ring_max_warp
    assert wired.bump[0] > scfg.ring_max_bump  # the cloud projector averages each ray over 1.5 mm: under 3 mm
    assert wired.score[0] == 0.0
    seals = noisy_flat_seals(scfg, rng)
    assert np.median([r.bump[0] for r in seals]) < 0.5 * scfg.ring_max_bump
    assert np.mean([r.score[0] > 0.0 for r in seals]) >= 0.9


def test_seal_cosine_term_is_the_angle_to_the_fitted_plane(scfg):
    tilt = np.radians(20.0)
    approach = np.array([np.sin(tilt), 0.0, -np.cos(tilt)])
    r = seal_at(grid(half=0.04), [0, 0, 0.02], approach, scfg)
    assert r.sigma[0] < 1e-4  # the ring's projection onto a plane is planar (up to the 1 mm grid)
    assert r.cos[0] == pytest.approx(np.cos(tilt), abs=0.006)
    assert r.score[0] == pytest.approx(np.cos(tilt), abs=0.01)


def test_normal_std_baseline_prefers_flat_over_a_corner():
    flat = grid()
    n_flat = np.tile([0.0, 0.0, 1.0], (len(flat), 1))
    # A 90-degree edge at x = 0: the top (x <= 0) faces +z, the side below it faces +x.
    side = np.array([[0.0, y, z] for y in np.arange(-0.03, 0.03, 0.001) for z in np.arange(0.0, 0.02, 0.001)])
    top = flat[flat[:, 0] <= 0]
    edge = np.vstack([top, side])
    n_edge = np.vstack([np.tile([0.0, 0.0, 1.0], (len(top), 1)), np.tile([1.0, 0.0, 0.0], (len(side), 1))])
    s_flat = normal_std_scores(cKDTree(flat), n_flat, None, np.array([[0, 0, 0.02]]), None, R_CUP, 5.0)
    s_edge = normal_std_scores(cKDTree(edge), n_edge, None, np.array([[-0.002, 0, 0.02]]), None, R_CUP, 5.0)
    assert s_flat[0] == pytest.approx(1.0)
    assert s_edge[0] < 0.5 * s_flat[0]


def test_cup_collision_sees_a_wall_beside_the_cup_and_a_bump_inside_it():
    geom = suction_geometry(R_CUP)
    plate = grid(half=0.08, step=0.002, z=0.0)
    e1, e2 = orthonormal_basis(DOWN[None])
    T = frames_from_axes(e1, e2, DOWN[None], np.array([[0.0, 0.0, 0.0]]))
    clear = cup_in_collision(T, cKDTree(plate), plate, geom, 0.002, 0.008, 0.05)
    wall = np.array([[0.03, y, z] for y in np.arange(-0.02, 0.02, 0.002) for z in np.arange(0.0, 0.08, 0.002)])  # 80 mm tall, 30 mm away
    with_wall = np.vstack([plate, wall])
    bump = np.vstack([plate, [[0.004, 0.0, 0.012]]])  # 12 mm up inside the cup's radius
    assert not clear[0]
    assert cup_in_collision(T, cKDTree(with_wall), with_wall, geom, 0.002, 0.008, 0.05)[0]
    assert cup_in_collision(T, cKDTree(bump), bump, geom, 0.002, 0.008, 0.05)[0]


def test_proposals_sit_on_objects_with_approach_into_the_surface(cfg, scfg, rng):
    obs = overhead([box((0.08, 0.06, 0.03), xy=(0.4, 0.1)), box((0.04, 0.04, 0.03), xy=(0.4, -0.1))])
    labels = np.where(obs.point_seg >= 2, obs.point_seg - 2, -1)
    normals = np.tile([0.0, 0.0, 1.0], (len(obs.points), 1))
    props, dense = propose_suctions(obs.points, normals, labels, scfg, suction_geometry(R_CUP), rng,
                                    obs.xyz_image, obs.K, obs.T_world_camera)
    assert len(props) > 0
    assert np.all(props.score > scfg.threshold) and np.all(np.diff(props.score) <= 1e-12)
    assert np.all(labels[props.point_index] == props.instance)
    assert np.allclose(props.T_world_tcp[:, :3, 2], DOWN)  # z = approach, into the top faces
    assert np.allclose(props.T_world_tcp[:, :3, 3], obs.points[props.point_index])
    assert np.all(dense[labels < 0] == 0.0)
    # Both boxes get suctions; NMS leaves no two within 1 cm.
    assert set(props.instance.tolist()) == {0, 1}
    d = np.linalg.norm(props.T_world_tcp[:, None, :3, 3] - props.T_world_tcp[None, :, :3, 3], axis=-1)
    assert np.all(d[np.triu_indices(len(props), 1)] >= scfg.nms_distance - 1e-9)


def tilt_deg(a, b):
    return np.degrees(np.arccos(np.clip(np.einsum("...d,...d->...", a, b), -1.0, 1.0)))


def test_cup_points_along_the_rim_plane_not_a_wrong_point_normal(scfg, rng):
    """Point normals 5 deg off a flat top (what a few noisy neighbours give): the cup still comes
    straight down onto it along the fitted rim plane's normal; with ``cup_axis: normal`` it would
    come down 5 deg tilted, along the point normal."""
    obs = overhead([box((0.08, 0.06, 0.03), xy=(0.4, 0.0))])
    labels = np.where(obs.point_seg >= 2, 0, -1)
    t = np.radians(5.0)
    normals = np.tile([np.sin(t), 0.0, np.cos(t)], (len(obs.points), 1))
    args = (obs.points, normals, labels)
    kw = dict(xyz_image=obs.xyz_image, K=obs.K, T_world_camera=obs.T_world_camera)
    rim, _ = propose_suctions(*args, scfg, suction_geometry(R_CUP), rng, **kw)
    point, _ = propose_suctions(*args, dataclasses.replace(scfg, cup_axis="normal"), suction_geometry(R_CUP), rng, **kw)
    assert len(rim) > 5 and len(point) > 5
    assert np.all(tilt_deg(rim.T_world_tcp[:, :3, 2], DOWN) < 0.3)
    assert np.allclose(tilt_deg(point.T_world_tcp[:, :3, 2], DOWN), 5.0, atol=1e-6)


def test_proposals_keep_the_lip_clear_of_the_face_edge(scfg, rng):
    """A 50 x 50 mm top and a 10 mm cup: with the 3 mm edge margin every cup centre lies within
    25 - 10 - 3 = 12 mm of the middle (plus a pixel's footprint, ~1.6 mm here); without it cups go to
    the very edge of what the 10 mm ring allows."""
    obs = overhead([box((0.05, 0.05, 0.03), xy=(0.4, 0.0))])
    labels = np.where(obs.point_seg >= 2, 0, -1)
    normals = np.tile([0.0, 0.0, 1.0], (len(obs.points), 1))
    kw = dict(xyz_image=obs.xyz_image, K=obs.K, T_world_camera=obs.T_world_camera)

    def reach(c):
        props, point_score = propose_suctions(obs.points, normals, labels, c, suction_geometry(R_CUP), rng, **kw)
        on = np.flatnonzero(point_score > c.threshold)
        assert len(props) > 0
        return np.max(np.abs(obs.points[on, :2] - [0.4, 0.0]))

    margin = scfg.edge_margin
    assert margin == pytest.approx(0.003)
    assert reach(scfg) <= 0.025 - R_CUP - margin + 0.0016
    assert reach(dataclasses.replace(scfg, edge_margin=0.0)) > 0.025 - R_CUP - 0.0016
