"""Reachability: the batched chain matches Pinocchio, a (coarse) map agrees with exact IK, answers
thousands of poses in milliseconds, and is cached on disk until the model or config changes."""

import time

import numpy as np
import pytest

from executive.config import load_config
from planning.arm_chain import ArmChain
from planning.ik import make_ik_solver
from planning.ik.seeds import home_configuration
from planning.reachability import Reachability, ReachabilityMap, approach_directions, direction_frames
from robot.transforms import T_from_xyz_rpy

COARSE = {"planning": {"reachability": {"step": 0.06, "z_levels": [0.03, 0.09], "tilts_deg": [0.0, 30.0],
                                        "azimuths": 4, "yaw_bins": 2, "library_size": 20000}}}


@pytest.fixture(scope="module")
def coarse_cfg():
    return load_config(overrides=COARSE)


@pytest.fixture(scope="module")
def maps(coarse_cfg, robot_model):
    return Reachability.load_or_build(robot_model, coarse_cfg)


def test_batched_chain_matches_pinocchio(robot_model, rng):
    for arm in ("left", "right"):
        chain = ArmChain(robot_model, arm)
        lim = robot_model.limits(arm)
        Q = rng.uniform(lim.lower, lim.upper, (50, 7))
        T = chain.tcp(Q)
        for q, t in zip(Q, T):
            np.testing.assert_allclose(t, robot_model.fk(robot_model.compose({arm: q}), robot_model.tcp_frame(arm)), atol=1e-12)
        # Jacobian columns against finite differences of the TCP position.
        Tq, o, z = chain.forward(Q[:1])
        J = chain.jacobian(Tq, o, z)[0]
        for j in range(7):
            dq = np.zeros(7)
            dq[j] = 1e-6
            fd = (chain.tcp(Q[:1] + dq)[0, :3, 3] - Tq[0, :3, 3]) / 1e-6
            np.testing.assert_allclose(J[:3, j], fd, atol=1e-5)


def test_direction_frames_point_the_tool_along_each_direction():
    d = approach_directions([0.0, 30.0, 60.0], 8)
    assert len(d) == 17 and np.allclose(np.linalg.norm(d, axis=1), 1)
    F = direction_frames(d)
    np.testing.assert_allclose(F[:, :, 2], d, atol=1e-12)
    np.testing.assert_allclose(F[0], T_from_xyz_rpy([0, 0, 0], [np.pi, 0, 0])[:3, :3], atol=1e-12)


def test_map_agrees_with_exact_ik_on_table_poses(coarse_cfg, robot_model, maps):
    home = home_configuration(robot_model, coarse_cfg)
    rng = np.random.default_rng(8)
    t = coarse_cfg.world.table
    for arm in ("left", "right"):
        ik = make_ik_solver(coarse_cfg, robot_model, arm)
        T = np.array([T_from_xyz_rpy([rng.uniform(*t.x_range), rng.uniform(*t.y_range), 0.03], [np.pi, 0, rng.uniform(-np.pi, np.pi)])
                      for _ in range(80)])
        predicted = maps.reachable(arm, T)
        exact = np.array([ik.solve(x, home, time_budget_s=0.02).success for x in T])
        assert 0.1 < exact.mean() < 0.9  # the table has both kinds of places for each arm
        # The map errs toward reachable (exact IK decides after it): it misses few reachable poses
        # and still rules out most of the unreachable ones.
        assert np.mean(predicted[exact]) >= 0.95
        assert np.mean(~predicted[~exact]) >= 0.5
        assert np.mean(predicted == exact) >= 0.75
        # Reachable cells carry a joint solution that is a good IK seed.
        m = maps.maps[arm]
        i = int(np.flatnonzero(predicted & exact)[0])
        seed = m.seed(T[i])
        assert seed is not None and robot_model.within_limits(seed, arm, tol=1e-6)


def test_thousands_of_poses_in_milliseconds(coarse_cfg, maps):
    rng = np.random.default_rng(0)
    T = np.tile(np.eye(4), (5000, 1, 1))
    T[:, :3, :3] = T_from_xyz_rpy([0, 0, 0], [np.pi, 0, 0])[:3, :3]
    T[:, :3, 3] = np.column_stack([rng.uniform(0.1, 0.6, 5000), rng.uniform(-0.7, 0.7, 5000), np.full(5000, 0.03)])
    maps.reachable("left", T[:10])
    t0 = time.perf_counter()
    out = maps.reachable("left", T)
    elapsed = time.perf_counter() - t0
    assert out.shape == (5000,) and out.dtype == bool
    assert elapsed < 0.05
    # Far outside the table nothing is reachable.
    T[:, 0, 3] = 2.0
    assert not maps.reachable("right", T).any()
    with pytest.raises(ValueError, match="valid: left, right"):
        maps.reachable("middle", T)
    # The module-level callable answers the same for the same config.
    from planning.reachability import reachable

    np.testing.assert_array_equal(reachable("left", T[:200], coarse_cfg), maps.reachable("left", T[:200]))


def test_map_is_cached_and_rebuilt_when_the_config_changes(robot_model, tmp_path, monkeypatch):
    monkeypatch.setenv("PGS_CACHE", str(tmp_path))
    small = {"planning": {"reachability": {"step": 0.15, "z_levels": [0.05], "tilts_deg": [0.0], "azimuths": 1,
                                           "yaw_bins": 1, "library_size": 2000, "iterations": 20, "seed_rounds": 1}}}
    cfg = load_config(overrides=small)
    built = ReachabilityMap.load_or_build(robot_model, cfg, "right")
    files = sorted(p.name for p in (tmp_path / "planning").glob("reach_right_*.npz"))
    assert len(files) == 1
    t0 = time.perf_counter()
    again = ReachabilityMap.load_or_build(robot_model, cfg, "right")
    assert time.perf_counter() - t0 < built.build_s + 0.5
    np.testing.assert_array_equal(again.reachable_cells, built.reachable_cells)
    np.testing.assert_allclose(again.seeds, built.seeds)
    changed = load_config(overrides={**small, "world": {"table": {"center": [0.40, 0.0]}}})
    ReachabilityMap.load_or_build(robot_model, changed, "right")
    assert len(list((tmp_path / "planning").glob("reach_right_*.npz"))) == 2
