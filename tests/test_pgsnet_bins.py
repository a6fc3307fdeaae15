"""Bin + residual coding and the TCP pose <-> angle parameters of the PGS network."""

import math

import numpy as np
import pytest

from perception.pgsnet.bins import (
    BinCoder, PrehensileCoding, angles_from_rotation, decode_params, encode_params, fold_symmetric,
    params_from_pose, pose_from_params, rotate_angles_z, rotation_from_angles)


@pytest.fixture(scope="module")
def coding(cfg):
    return PrehensileCoding.from_config(cfg.network.bins)


def test_coders_span_the_papers_ranges(coding, cfg):
    b = cfg.network.bins
    by = {c.name: c for c in coding.grasp}
    assert (by["x"].start, by["x"].stop) == pytest.approx((-b.center_range_m, b.center_range_m))
    assert (by["width"].start, by["width"].stop) == pytest.approx(b.width_range_m)
    assert (by["theta1"].start, by["theta1"].stop) == pytest.approx((0.0, 2 * math.pi))
    assert (by["theta2"].start, by["theta2"].stop) == pytest.approx((0.0, math.pi / 2))
    assert (by["theta3"].start, by["theta3"].stop) == pytest.approx((-math.pi, math.pi))
    assert [c.name for c in coding.suction] == ["theta1", "theta2", "theta3"]


def test_round_trip_is_exact_for_every_grasp_and_suction_parameter(coding, rng):
    for coders in (coding.grasp, coding.suction):
        lo = np.array([c.start for c in coders])
        hi = np.array([c.stop for c in coders])
        vals = rng.uniform(lo, hi, size=(2000, len(coders)))
        bins, res = encode_params(coders, vals)
        assert bins.dtype == np.int64 and np.all(bins >= 0)
        assert np.all(bins < np.array([c.num_bins for c in coders]))
        assert np.all((res >= 0) & (res <= 1))
        np.testing.assert_allclose(decode_params(coders, bins, res), vals, atol=1e-6)
        # the bin alone locates the value within one bin width
        delta = np.array([c.delta for c in coders])
        centre = decode_params(coders, bins, np.full_like(res, 0.5))
        err = np.abs(centre - vals)
        for i, c in enumerate(coders):  # periodic: compare on the circle
            if c.periodic:
                span = c.stop - c.start
                err[:, i] = np.minimum(err[:, i], span - err[:, i])
        assert np.all(err <= delta / 2 + 1e-9)


def test_bin_formula_matches_the_paper():
    c = BinCoder("theta", 0.0, math.pi / 6, 12, periodic=True)
    b, r = c.encode(np.array([0.4 * math.pi]))  # 72 deg: bin 2 (60..90), residual 12/30
    assert b[0] == 2 and r[0] == pytest.approx(0.4)


def test_edge_values():
    elev = BinCoder("theta2", 0.0, (math.pi / 2) / 6, 6)
    b, r = elev.encode(np.array([0.0, math.pi / 2, -0.1, 2.0]))
    assert list(b) == [0, 5, 0, 5] and r[0] == 0 and r[1] == pytest.approx(1.0)  # clipped into range
    np.testing.assert_allclose(elev.decode(b, r), [0.0, math.pi / 2, 0.0, math.pi / 2], atol=1e-7)
    az = BinCoder("theta1", 0.0, 2 * math.pi / 12, 12, periodic=True)
    b, r = az.encode(np.array([2 * math.pi, -1e-12, 2 * math.pi + 0.1, -0.1]))
    np.testing.assert_allclose(az.decode(b, r), [0.0, 0.0, 0.1, 2 * math.pi - 0.1], atol=1e-6)
    assert b[0] == 0 and b[3] == 11
    inplane = BinCoder("theta3", -math.pi, 2 * math.pi / 12, 12, periodic=True)
    b, r = inplane.encode(np.array([math.pi, -math.pi]))  # pi wraps to -pi
    assert list(b) == [0, 0] and np.allclose(r, 0)
    x = BinCoder("x", -0.04, 0.01, 8)
    b, r = x.encode(np.array([-0.04, 0.04, 0.0, 0.1]))
    assert list(b) == [0, 7, 4, 7]


def _random_upper_poses(rng, n, symmetric=False):
    theta1 = rng.uniform(0, 2 * math.pi, n)
    theta2 = rng.uniform(0.05, math.pi / 2, n)
    theta3 = rng.uniform(-math.pi / 2, math.pi / 2, n) if symmetric else rng.uniform(-math.pi, math.pi, n)
    ang = np.stack([theta1, theta2, theta3], axis=1)
    return pose_from_params(rng.uniform(-1, 1, (n, 3)), ang), ang


def test_decoded_rotations_are_proper_and_match_the_angle_definitions(rng):
    T, ang = _random_upper_poses(rng, 500)
    R = T[:, :3, :3]
    np.testing.assert_allclose(np.einsum("nji,njk->nik", R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-9)
    z, y = R[:, :, 2], R[:, :, 1]
    assert np.all(z[:, 2] <= 0)  # approach from above
    np.testing.assert_allclose(np.arcsin(-z[:, 2]), ang[:, 1], atol=1e-9)  # elevation of -z
    np.testing.assert_allclose(np.arctan2(y[:, 1], y[:, 0]), ang[:, 2], atol=1e-9)  # projected closing axis


def test_pose_params_round_trip(rng):
    T, ang = _random_upper_poses(rng, 500)
    ctr, back = params_from_pose(T)
    np.testing.assert_allclose(back, ang, atol=1e-9)
    np.testing.assert_allclose(pose_from_params(ctr, back), T, atol=1e-9)


def test_symmetric_folding_gives_the_same_grasp_turned_by_pi(rng):
    T, _ = _random_upper_poses(rng, 300)
    _, ang = params_from_pose(T, symmetric=True)
    assert np.all((ang[:, 2] >= -math.pi / 2) & (ang[:, 2] < math.pi / 2))
    T2 = pose_from_params(T[:, :3, 3], ang)
    flip = np.diag([-1.0, -1.0, 1.0])
    same = np.all(np.isclose(T2[:, :3, :3], T[:, :3, :3], atol=1e-9), axis=(1, 2))
    turned = np.all(np.isclose(T2[:, :3, :3], T[:, :3, :3] @ flip, atol=1e-9), axis=(1, 2))
    assert np.all(same | turned) and turned.any()
    np.testing.assert_allclose(fold_symmetric(np.array([math.pi / 2, -math.pi / 2, 3.0])),
                               [-math.pi / 2, -math.pi / 2, 3.0 - math.pi])


def test_top_down_pick_is_the_interfaces_rpy(rng):
    """A top-down pick is rpy [pi, 0, yaw]: elevation pi/2, azimuth 0 by convention."""
    from robot.transforms import rpy_to_matrix

    for yaw in rng.uniform(-math.pi, math.pi, 20):
        R = rpy_to_matrix([math.pi, 0.0, yaw])
        ang = angles_from_rotation(R)
        assert ang[0] == 0.0 and ang[1] == pytest.approx(math.pi / 2)
        np.testing.assert_allclose(rotation_from_angles(*ang), R, atol=1e-9)


def test_turning_the_scene_about_z_shifts_theta1_and_theta3(rng):
    T, ang = _random_upper_poses(rng, 200, symmetric=True)
    phi = 0.7
    c, s = math.cos(phi), math.sin(phi)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    _, expect = params_from_pose(np.einsum("ij,njk->nik", np.block([[Rz, np.zeros((3, 1))], [np.zeros((1, 3)), 1]]), T),
                                 symmetric=True)
    np.testing.assert_allclose(rotate_angles_z(ang, phi, symmetric=True), expect, atol=1e-9)
