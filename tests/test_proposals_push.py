"""Push proposals: toward the centre (or the picking arm's side), starting outside the object, a stroke
that brings it into the picking arm's reach, no ploughing into neighbours."""

from dataclasses import dataclass

import numpy as np
import pytest
import trimesh

from perception.scorer import AnalyticScorer
from proposal_scenes import box, overhead, pen


def band_reach(arm, T):
    """CONTRACTS.md's reach bands (top-down); a tilted (push) tool reaches the outer strips too."""
    T = np.asarray(T)
    x, y = T[:, 0, 3], T[:, 1, 3]
    tilted = T[:, 2, 2] > -np.cos(np.radians(15.0))
    outer = np.where(tilted, 0.70, 0.53)
    ok = (x >= 0.15) & (x <= 0.50)
    return ok & ((y >= -0.28) & (y <= outer) if arm == "left" else (y <= 0.28) & (y >= -outer))


@pytest.fixture(scope="module")
def scorer(cfg):
    assert cfg.robot.tools.left == "suction" and cfg.robot.tools.right == "gripper"
    return AnalyticScorer(cfg)


def check_push_geometry(cfg, obs, props, push):
    pts = obs.points[props.segmentation.instance(push.object).points][:, :2]
    u = push.direction
    start, end = push.T_start[:2, 3], push.T_end[:2, 3]
    ahead = (pts - start) @ u
    # The start is behind the object (against the push) by at least the protecting distance.
    assert np.all(ahead >= cfg.proposals.push.protect_distance - 1e-9)
    assert np.isclose(np.linalg.norm(u), 1.0)
    assert np.allclose(end - start, (cfg.proposals.push.protect_distance + push.stroke) * u)
    # The tool's lowest point rides at the push height (lower for an object lower than twice it).
    assert push.T_start[2, 3] >= cfg.proposals.push.min_height - 1e-9
    return pts


def test_pen_on_the_suction_side_is_pushed_toward_the_gripper(cfg, scorer):
    """Push-to-grasp: a pen where only the left (suction) arm reaches."""
    centre_xy = np.array([0.36, 0.42])
    obs = overhead([pen(radius=0.005, length=0.12, xy=centre_xy, yaw=0.0)])
    props = scorer.score(obs, reachable=band_reach)
    assert len(props.grasps) > 0 and len(props.suctions) == 0
    assert not np.any(band_reach("right", props.grasps.T_world_tcp))
    assert len(props.pushes) >= 1
    push = props.pushes[0]
    assert push.arm == "left" and push.target_arm == "right" and push.reaches
    to_centre = np.array([0.36, 0.0]) - centre_xy
    assert push.direction @ to_centre / np.linalg.norm(to_centre) > np.cos(np.radians(41.0))
    pts = check_push_geometry(cfg, obs, props, push)
    # After the stroke the pen's grasps are within the right arm's reach.
    moved = props.grasps.T_world_tcp.copy()
    moved[:, :2, 3] += push.stroke * push.direction
    assert np.any(band_reach("right", moved))
    assert pts[:, 1].mean() + push.stroke * push.direction[1] <= 0.28 + 0.02


def test_push_height_is_half_the_object_down_to_the_minimum(cfg):
    from perception.push_proposals import push_height

    c = cfg.proposals.push
    assert push_height(np.full(50, 0.020), c) == pytest.approx(c.height)  # a pen, a box: the shipped 4 mm
    assert push_height(np.full(50, 0.005), c) == pytest.approx(0.0025)  # a 5 mm wire: at its middle
    assert push_height(np.full(50, 0.001), c) == pytest.approx(c.min_height)
    # A stray high point does not lift it (the 95th percentile of the object's points).
    assert push_height(np.r_[np.full(99, 0.005), 0.05], c) == pytest.approx(0.0025, abs=1e-4)


def test_raised_push_height_is_half_the_object_up_to_the_limit_or_none(cfg):
    import dataclasses

    from perception.push_proposals import MIN_PUSH_RAISE, raised_push_height

    c = cfg.proposals.push
    assert raised_push_height(np.full(50, 0.040), c) == pytest.approx(0.020)  # a lying bottle: at its axis
    assert raised_push_height(np.full(50, 0.066), c) == pytest.approx(c.raise_height)  # a lying can: at most
    # Not 4 mm over the push height: no raised push (a pen, a wire clip).
    assert raised_push_height(np.full(50, 0.010), c) is None
    assert raised_push_height(np.full(50, 0.004), c) is None
    assert raised_push_height(np.full(50, 2 * (c.height + MIN_PUSH_RAISE)), c) == pytest.approx(c.height + MIN_PUSH_RAISE)
    assert raised_push_height(np.full(50, 0.040), dataclasses.replace(c, raise_height=0.0)) is None


def test_a_push_out_of_reach_at_the_table_is_proposed_with_the_tool_higher(cfg):
    """A lying bottle where only the suction arm reaches, with an arm that reaches its push start only
    12 mm or more over the table: the push is proposed at the raised height (half the bottle's,
    2 cm), not at 4 mm; with ``raise_height: 0`` none is."""
    import dataclasses

    from perception.push_proposals import push_tool

    bottle = trimesh.creation.cylinder(radius=0.02, height=0.12, sections=48)
    T = trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0])
    T[:3, 3] = [0.36, 0.42, 0.02]
    bottle.apply_transform(T)
    obs = overhead([bottle])
    tool = push_tool("suction", AnalyticScorer(cfg).gripper, AnalyticScorer(cfg).suction)

    def high_reach(arm, T):
        T = np.asarray(T)
        low = T[:, 2, 3] + np.min(np.einsum("kj,nij->nki", tool.tip, T[:, :3, :3])[..., 2], axis=1)
        return band_reach(arm, T) & (low >= 0.012)

    def pushes(raise_height):
        c = dataclasses.replace(cfg, proposals=dataclasses.replace(
            cfg.proposals, push=dataclasses.replace(cfg.proposals.push, raise_height=raise_height)))
        props = AnalyticScorer(c).score(obs, reachable=lambda arm, T: band_reach(arm, T) if arm == "right" else high_reach(arm, T))
        return [p for p in props.pushes if p.arm == "left"]

    raised = pushes(0.02)
    assert raised
    for p in raised:
        low = p.T_start[2, 3] + float(np.min((tool.tip @ p.T_start[:3, :3].T)[:, 2]))
        assert 0.012 <= low <= 0.02 + 1e-6, low
    assert not pushes(0.0)


def test_a_thin_wire_on_the_suction_side_is_pushed_at_its_middle(cfg, scorer):
    """A wire clip lying flat (5 mm tall) where only the suction arm reaches: it has grasps (the pads
    cover its whole height with the fingertips at the table), so it is pushed toward the gripper,
    the tool's lowest point at half its height (at 4 mm it rides over the top)."""
    def first_push(radius):
        obs = overhead([pen(radius=radius, length=0.06, xy=(0.36, 0.42), yaw=0.7)])
        props = scorer.score(obs, reachable=band_reach)
        assert len(props.grasps) > 0 and len(props.pushes) >= 1
        push = props.pushes[0]
        assert push.arm == "left" and push.target_arm == "right"
        return push

    wire, thick = first_push(0.0025), first_push(0.005)
    if abs(wire.T_start[2, 2] - thick.T_start[2, 2]) < 1e-6:  # the same tool tilt: heights compare directly
        assert thick.T_start[2, 3] - wire.T_start[2, 3] == pytest.approx(cfg.proposals.push.height - 0.0025, abs=3e-4)


def test_wide_box_on_the_gripper_side_is_pushed_toward_the_suction(cfg, scorer):
    """Push-to-suction: a box too wide to grasp where only the right (gripper) arm reaches."""
    obs = overhead([box((0.09, 0.07, 0.03), xy=(0.33, -0.45))])
    props = scorer.score(obs, reachable=band_reach)
    assert len(props.grasps) == 0 and len(props.suctions) > 0
    push = props.pushes[0]
    assert push.arm == "right" and push.target_arm == "left" and push.reaches
    assert push.direction[1] > 0.5
    check_push_geometry(cfg, obs, props, push)


def test_objects_in_reach_are_not_pushed(scorer):
    obs = overhead([box((0.09, 0.07, 0.03), xy=(0.35, 0.0)), pen(xy=(0.40, 0.15))])
    props = scorer.score(obs, reachable=band_reach)
    assert len(props.instances) == 2 and props.pushes == ()
    assert scorer.score(obs).pushes == ()  # no reach test, no pushes


def test_a_push_does_not_plough_into_a_neighbour(cfg, scorer):
    """A box right between a thin standing cylinder (grasp only: the 10 mm cup overhangs it) and the
    centre: the straight push is refused, a turned one is taken, and no proposal sweeps into the box."""
    obj_xy = np.array([0.36, 0.42])
    post = trimesh.creation.cylinder(radius=0.009, height=0.04, sections=24)
    post.apply_translation([obj_xy[0], obj_xy[1], 0.02])
    blocker = box((0.025, 0.025, 0.03), xy=(0.36, 0.37))  # below the pusher's housing
    obs = overhead([post, blocker])
    props = scorer.score(obs, reachable=band_reach)
    lab = props.segmentation.labels
    post_id = int(np.bincount(lab[(obs.point_seg == 2) & (lab >= 0)]).argmax())
    assert not any(props.suctions.instance == post_id) and any(props.grasps.instance == post_id)
    pushes = [p for p in props.pushes if p.object == post_id]
    assert pushes, "some turned direction is free"
    other = obs.points[obs.point_seg == 3][:, :2]
    for p in pushes:
        pts = check_push_geometry(cfg, obs, props, p)
        u, v = p.direction, np.array([-p.direction[1], p.direction[0]])
        c = obs.points[props.segmentation.instance(p.object).points].mean(axis=0)[:2]
        s_obj, r_obj = (pts - c) @ u, (pts - c) @ v
        s_o, r_o = (other - c) @ u, (other - c) @ v
        swept = (s_o >= s_obj.min()) & (s_o <= s_obj.max() + p.stroke) & (r_o >= r_obj.min()) & (r_o <= r_obj.max())
        assert not swept.any()
        assert p.direction @ [0.0, -1.0] < np.cos(np.radians(10.0))  # not straight at the blocker


def test_image_form_matches_the_world_form(cfg, scorer):
    obs = overhead([pen(radius=0.005, length=0.12, xy=(0.36, 0.42), yaw=0.0)])
    push = scorer.score(obs, reachable=band_reach).pushes[0]
    x1, y1, x2, y2 = push.world
    z = cfg.proposals.push.height
    uv = obs.project(np.array([[x1, y1, z], [x2, y2, z]]))
    x, y, theta, d = push.image
    assert (x, y) == pytest.approx(tuple(uv[0]), abs=1e-6)
    assert theta == pytest.approx(np.arctan2(*(uv[1] - uv[0])[::-1]), abs=1e-6)
    assert d == pytest.approx(np.linalg.norm(uv[1] - uv[0]), abs=1e-6)
    # World y runs along image -x (the overhead camera): a push toward -y runs toward image +x.
    assert np.cos(theta) > 0.5


def test_a_start_on_a_neighbour_moves_behind_it_and_shoves_it(cfg, scorer):
    """A low box lies right behind a pen on the suction side, where every push toward the gripper
    would bring the tool down: without a setback there is no push; with it the tool comes down behind
    the box and shoves it along (a plough's score), the box staying on the table."""
    from executive.config import load_config

    pen_xy = np.array([0.36, 0.42])
    obs = overhead([pen(radius=0.005, length=0.12, xy=pen_xy, yaw=0.0), box((0.12, 0.03, 0.02), xy=(0.36, 0.455))])
    lab_of = lambda props, k: int(np.bincount(props.segmentation.labels[(obs.point_seg == k) & (props.segmentation.labels >= 0)]).argmax())
    none = AnalyticScorer(load_config(overrides={"proposals": {"push": {"max_setback": 0.0}}})).score(obs, reachable=band_reach)
    assert not [p for p in none.pushes if p.object == lab_of(none, 2)]
    props = scorer.score(obs, reachable=band_reach)
    pen_id = lab_of(props, 2)
    pushes = [p for p in props.pushes if p.object == pen_id]
    assert pushes
    box_pts = obs.points[obs.point_seg == 3][:, :2]
    pcfg = cfg.proposals.push
    for p in pushes:
        assert p.arm == "left" and p.target_arm == "right"
        u, start, end = p.direction, p.T_start[:2, 3], p.T_end[:2, 3]
        assert np.all((box_pts - start) @ u > 0.0)  # the whole box lies ahead of the tool's start
        travel = np.linalg.norm(end - start)
        assert pcfg.protect_distance + p.stroke < travel <= pcfg.protect_distance + p.stroke + pcfg.max_setback + 1e-9
        assert p.score <= pcfg.plough_factor + 1e-9


def _housing_clearance(push, points, tool, protect):
    """[m] Smallest axial gap between the tool's housing cylinder and the ``points`` under it, the tip
    where it meets the object (the start moved on by the protecting distance); inf when none is under it."""
    T = push.T_start.copy()
    T[:2, 3] += protect * push.direction
    local = (points - T[:3, 3]) @ T[:3, :3]
    under = np.hypot(local[:, 0], local[:, 1]) <= tool.housing_radius
    return float(np.min(local[under, 2] - tool.housing_z)) if under.any() else np.inf


def _post_pushes(scorer, height):
    """A grasp-only post (9 mm radius: the cup overhangs it) ``height`` [m] tall where only the suction arm
    reaches: its pushes, the pushing tool, each push's lowest tool point [m] and the post's points."""
    from perception.push_proposals import push_tool

    post = trimesh.creation.cylinder(radius=0.009, height=height, sections=24)
    post.apply_translation([0.36, 0.42, height / 2])
    obs = overhead([post])
    props = scorer.score(obs, reachable=band_reach)
    assert len(props.suctions) == 0 and len(props.grasps) > 0 and props.pushes
    tool = push_tool("suction", scorer.gripper, scorer.suction)
    own = obs.points[props.segmentation.instance(props.pushes[0].object).points]
    lows = [p.T_start[2, 3] + float(np.min((tool.tip @ p.T_start[:3, :3].T)[:, 2])) for p in props.pushes]
    return props.pushes, tool, lows, own


def test_a_tall_object_is_pushed_with_the_housing_clear_of_its_top(cfg, scorer):
    """A 6 cm post (grasp only: the cup overhangs it) where only the suction arm reaches: at the 4 mm
    push height the housing, 4 cm above the cup, would come down on its top as the tip meets it, so
    the tool rides higher (below the post's middle) and the housing clears the top."""
    pushes, tool, lows, own = _post_pushes(scorer, 0.06)
    c = cfg.proposals.push
    for push, low in zip(pushes, lows):
        assert push.arm == "left"
        assert c.height + 0.002 - 1e-9 <= low <= 0.03 + 1e-9  # raised, at most to the post's middle
        assert _housing_clearance(push, own, tool, c.protect_distance) >= c.path_clearance - 1e-9


def test_a_tilted_push_tool_leans_toward_the_shoulder_or_along_the_stroke():
    from perception.push_proposals import TILT_LEANS, push_frames, push_tool, shoulder_xy
    from perception.tool_geometry import gripper_geometry, suction_geometry

    tool = push_tool("suction", gripper_geometry(), suction_geometry())
    u = np.array([0.0, -1.0])
    start, end = np.array([0.30, 0.50]), np.array([0.30, 0.40])
    for lean in TILT_LEANS:
        T = push_frames(start, end, u, tool, np.radians(30.0), "left", 0.0, 0.004, lean=lean)
        z = T[:, :3, 2]
        assert np.allclose(np.degrees(np.arccos(-z[:, 2])), 30.0)
        x = T[:, :3, 0]  # along the push, square to the tool axis
        assert np.allclose(np.einsum("ij,ij->i", x, z), 0.0, atol=1e-9) and np.all(x[:, :2] @ u > 0.8)
        if lean == "stroke":  # the tip ahead of the top along the push
            assert np.allclose(z[:, :2] / np.linalg.norm(z[:, :2], axis=1, keepdims=True), u)
        else:  # the tip away from the shoulder
            away = (T[:, :2, 3] - shoulder_xy("left"))
            away /= np.linalg.norm(away, axis=1, keepdims=True)
            assert np.allclose(z[:, :2] / np.linalg.norm(z[:, :2], axis=1, keepdims=True), away)
        low = T[:, 2, 3] + np.min(np.einsum("kj,nij->nki", tool.tip, T[:, :3, :3])[..., 2], axis=1)
        assert np.allclose(low, 0.004)
    with pytest.raises(ValueError, match="shoulder, stroke"):
        push_frames(start, end, u, tool, 0.5, "left", 0.0, 0.004, lean="up")


def test_a_post_too_tall_for_the_housing_to_clear_is_pushed_as_a_shove(cfg, scorer):
    """A 12 cm post: at half its height the housing still comes down on its top, tilted it leans on it,
    so no pose keeps the housing clear; the least tilted reachable pose at the push height is
    proposed, scored as a shove (times ``plough_factor``)."""
    pushes, tool, lows, own = _post_pushes(scorer, 0.12)
    c = cfg.proposals.push
    for push, low in zip(pushes, lows):
        assert low == pytest.approx(c.height, abs=1e-6)
        assert push.score <= c.plough_factor + 1e-9
        assert _housing_clearance(push, own, tool, c.protect_distance) < c.path_clearance


def test_no_push_brings_the_housing_near_a_fixture(cfg, scorer, monkeypatch):
    """Fixed obstacles the camera does not segment (the drop-off bins' walls) keep the housing away:
    a small block put where the best push's housing would pass rules that pose out, also as a shove."""
    from perception.push_proposals import _in_housing, fixture_points, push_tool

    obs = overhead([pen(radius=0.005, length=0.12, xy=(0.36, 0.42), yaw=0.0)])
    best = scorer.score(obs, reachable=band_reach).pushes[0]
    tool = push_tool("suction", scorer.gripper, scorer.suction)
    centre = best.T_start[:3, :3] @ [0.0, 0.0, tool.housing_z - 0.5 * tool.housing_height] + best.T_start[:3, 3]
    block = fixture_points([("block", centre, np.array([0.01, 0.01, 0.01]))])
    assert len(block) == 27 and np.allclose(block.min(axis=0), centre - 0.01) and np.allclose(block.max(axis=0), centre + 0.01)
    monkeypatch.setattr(scorer, "bin_wall_points", block)
    pushes = scorer.score(obs, reachable=band_reach).pushes
    for p in pushes:
        for d in np.linspace(0.0, 1.0, 11):
            T = p.T_start.copy()
            T[:3, 3] += d * (p.T_end[:3, 3] - p.T_start[:3, 3])
            assert not np.any(_in_housing(block, T, tool, cfg.proposals.push.path_clearance))
    assert not any(np.allclose(p.T_start, best.T_start) for p in pushes)


def test_pushes_are_made_when_first_read_and_book_their_time(cfg):
    """The scorer hands pushes out unmade (most perception steps end in a pick); reading them makes
    them once, books their wall time, and a carried-over copy filters the same proposals."""
    from perception.push_proposals import DeferredPushes

    calls = []

    def make():
        calls.append(1)
        return (_FakePush(3), _FakePush(5))

    times = {"total": 1.0}
    d = DeferredPushes(make, lambda dt: times.update(push=dt * 1000.0))
    assert not d.made and not calls and "push" not in times
    kept = d.filtered(lambda p: p.object != 3)
    assert len(d) == 2 and d.made and calls == [1] and times["push"] >= 0.0
    assert [p.object for p in d] == [3, 5] and d[1].object == 5 and len(d) == 2 and calls == [1]
    assert kept == (_FakePush(5),) and not DeferredPushes(lambda: ()) and DeferredPushes(lambda: ()) == ()


@dataclass(frozen=True)
class _FakePush:
    object: int
