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
        # and still rules out most of the unreachable ones. (These poses lie at the lower height, so
        # only its cells count: the coarse 6 cm cells miss a few more than the shipped 4 cm ones.)
        assert np.mean(predicted[exact]) >= 0.9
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


def test_below_the_lowest_height_only_the_lowest_counts(coarse_cfg, maps):
    # A cell reachable at the upper height (9 cm) but not at the lower (3 cm): a tool pose between the
    # two is reachable (the map errs toward reachable), one below the lower is not (near the edge of
    # reach the arm reaches farther the higher the tool, so the upper height would lie for it).
    m = maps.maps["left"]
    lower, upper = m.reachable_cells[:, :, 0], m.reachable_cells[:, :, 1]
    ix, iy, idir, iyaw = (int(i[0]) for i in np.nonzero(upper & ~lower))
    T = np.eye(4)
    T[:3, :3] = direction_frames(m.grid.directions[idir:idir + 1])[0] @ T_from_xyz_rpy([0, 0, 0], [0, 0, m.grid.yaws[iyaw]])[:3, :3]
    T[:3, 3] = [m.grid.xs[ix], m.grid.ys[iy], 0.06]
    assert m.query(T[None])[0]
    T[2, 3] = 0.01
    assert not m.query(T[None])[0]
    T[2, 3] = m.grid.zs[0]
    assert not m.query(T[None])[0]


def test_map_agrees_with_exact_ik_on_low_poses_at_the_edge_of_reach(cfg, robot_model):
    # Push strokes run 4-10 mm above the table and grasps 2-5 cm, out where reach ends: the shipped
    # map must not take many such poses for reachable that IK finds out of reach (a push it proposes
    # there fails to plan, and the object is given up), nor miss many that IK reaches.
    reach = Reachability.load_or_build(robot_model, cfg)
    home = home_configuration(robot_model, cfg)
    rng = np.random.default_rng(3)
    predicted, exact = [], []
    for arm, shoulder in (("left", np.array(cfg.scene.shoulder_left_xy)), ("right", np.array(cfg.scene.shoulder_right_xy))):
        ik = make_ik_solver(cfg, robot_model, arm)
        n = 0
        while n < 50:
            xy = np.array([rng.uniform(*cfg.world.table.x_range), rng.uniform(*cfg.world.table.y_range)])
            r = np.linalg.norm(xy - shoulder)
            if not 0.42 <= r <= 0.58:
                continue
            away = (xy - shoulder) / r
            tilt = np.radians(rng.choice([0.0, 30.0]))  # straight down or tilted away from the shoulder, as pushes are
            z_axis = np.array([np.sin(tilt) * away[0], np.sin(tilt) * away[1], -np.cos(tilt)])
            T = np.eye(4)
            T[:3, :3] = direction_frames(z_axis[None])[0] @ T_from_xyz_rpy([0, 0, 0], [0, 0, rng.uniform(-np.pi, np.pi)])[:3, :3]
            T[:3, 3] = [*xy, rng.choice([0.004, 0.01, 0.02, 0.035])]
            predicted.append(bool(reach.reachable(arm, T[None])[0]))
            exact.append(ik.solve(T, home, time_budget_s=0.05).success)
            n += 1
    predicted, exact = np.array(predicted), np.array(exact)
    assert 0.2 < exact.mean() < 0.8  # the band holds both kinds of poses
    assert np.mean(exact[predicted]) >= 0.85  # few false positives (the query over two heights had ~45 % here)
    assert np.mean(predicted[exact]) >= 0.85  # few reachable poses missed
