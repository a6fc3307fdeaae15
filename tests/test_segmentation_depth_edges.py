"""The depth_edges segmentation: touching objects part at depth jumps and concave creases, an object's
own convex edges do not split it, thin and porous objects stay whole. Views of the shipped sensor
(1032 x 772 px) with 0.5 mm depth noise: ray cast trimesh scenes, and a MuJoCo capture of library
objects (noise model on: depth noise, edge dropouts)."""

from dataclasses import replace

import numpy as np
import pytest
import trimesh

from executive.config import ConfigError, load_config
from perception.depth_edges import depth_edge_segmentation, object_mask
from perception.observation import Observation
from perception.scorer import AnalyticScorer
from perception.segmentation import NOISE, TABLE
from proposal_scenes import box, overhead, pen
from robot.library.families import family
from robot.placement import box_corners, local_bounds
from robot.transforms import make_T

NOISE_STD = 0.0005  # [m] the sensor's depth noise


def segment(cfg, obs):
    return depth_edge_segmentation(obs.points, obs.xyz_image, obs.T_world_camera, obs.K, obs.cloud_pixel,
                                   cfg.proposals.segmentation)


def owners(seg, point_seg):
    """Per simulator id (>= 2): {instance id: cloud points of that object in it} (table / noise left out)."""
    out = {}
    for k in np.unique(point_seg[point_seg >= 2]):
        lab, cnt = np.unique(seg.labels[(point_seg == k) & (seg.labels >= 0)], return_counts=True)
        out[int(k)] = dict(zip(lab.tolist(), cnt.tolist()))
    return out


def assert_one_instance_each(seg, point_seg, share=0.97):
    """Every object is (>= share of its labelled points in) one instance of its own, no instance
    holds two objects' points beyond 1 - share."""
    own = owners(seg, point_seg)
    used = {}
    for k, insts in own.items():
        assert insts, f"object {k} has no instance"
        best = max(insts, key=insts.get)
        assert insts[best] >= share * sum(insts.values()), f"object {k} split: {insts}"
        assert best not in used, f"objects {used.get(best)} and {k} share instance {best}"
        used[best] = k
        inst_pts = seg.instance(best).points
        assert np.mean(point_seg[inst_pts] == k) >= share, f"instance {best} of object {k} mixes objects"
    return used


def chamfered_box(size, xy, chamfer=0.003) -> trimesh.Trimesh:
    """A box standing on the table whose top edges are bevelled by ``chamfer`` [m] (as real boxes,
    books and blocks are rounded: two of them side by side meet in a V-groove)."""
    sx, sy, sz = np.asarray(size) / 2
    c = chamfer
    corners = [(x, y, z) for x in (-sx, sx) for y in (-sy, sy) for z in (0.0, 2 * sz - c)]
    corners += [(x, y, 2 * sz) for x in (-sx + c, sx - c) for y in (-sy + c, sy - c)]
    m = trimesh.convex.convex_hull(np.array(corners))
    m.apply_translation([xy[0], xy[1], 0.0])
    return m


@pytest.fixture(scope="module")
def cfg():
    return load_config()


@pytest.mark.parametrize("layout", ["along_y", "along_x"])
def test_touching_boxes_of_different_heights_are_two_instances(cfg, layout):
    # Boxes of 20-30 mm and 45-55 mm pressed together: the taller one's side face meets the lower top
    # in a concave crease where it faces the camera, and occludes the lower top (a depth jump) where
    # the lower box lies behind it. (Side faces of the two that are flush in one plane would join them.)
    if layout == "along_y":
        meshes = [box((0.06, 0.05, 0.03), xy=(0.35, 0.10)), box((0.05, 0.05, 0.055), xy=(0.352, 0.15)),
                  box((0.05, 0.04, 0.045), xy=(0.30, -0.20)), box((0.06, 0.05, 0.02), xy=(0.31, -0.245))]
    else:
        meshes = [box((0.05, 0.06, 0.03), xy=(0.30, 0.05)), box((0.05, 0.05, 0.055), xy=(0.35, 0.045)),
                  box((0.05, 0.05, 0.045), xy=(0.40, -0.25)), box((0.05, 0.04, 0.02), xy=(0.45, -0.255))]
    obs = overhead(meshes, noise=NOISE_STD)
    seg = segment(cfg, obs)
    assert_one_instance_each(seg, obs.point_seg)
    assert len(seg.instances) == 4 and seg.method == "depth_edges"
    assert np.all(seg.labels[obs.point_seg == 1] == TABLE)


def test_touching_equal_height_boxes_part_at_the_crease_between_them(cfg):
    # Equal tops (35 mm) side by side with bevelled edges: the only cue is the V-groove along the
    # contact (flush sharp-edged tops would be one plane to any depth sensor).
    meshes = [chamfered_box((0.06, 0.05, 0.035), (0.33, 0.050)), chamfered_box((0.06, 0.05, 0.035), (0.336, 0.100)),
              chamfered_box((0.05, 0.06, 0.035), (0.40, -0.15)), chamfered_box((0.05, 0.06, 0.035), (0.45, -0.157))]
    obs = overhead(meshes, noise=NOISE_STD)
    seg = segment(cfg, obs)
    assert_one_instance_each(seg, obs.point_seg)


def test_a_box_and_its_visible_side_face_are_one_instance(cfg):
    # A 100 mm tall box 40 cm from under the camera: its +x face is seen 18 deg off grazing.
    obs = overhead([box((0.04, 0.04, 0.10), xy=(0.22, 0.0)), box((0.03, 0.05, 0.06), xy=(0.25, 0.30), yaw=0.5)],
                   noise=NOISE_STD)
    seg = segment(cfg, obs)
    pts = obs.points
    side = (obs.point_seg == 2) & (pts[:, 0] > 0.22 + 0.018) & (pts[:, 2] > 0.01) & (pts[:, 2] < 0.095)
    assert side.sum() > 30  # the face is in view
    assert_one_instance_each(seg, obs.point_seg, share=0.99)
    top = (obs.point_seg == 2) & (pts[:, 2] > 0.099)
    assert len(np.unique(seg.labels[side | top])) == 1


def test_a_thin_pen_and_a_mesh_basket_stay_whole(cfg):
    basket = family("porous").sample(np.random.default_rng(4), "basket_0", kind="basket").obj.geometry.visual.copy()
    basket.apply_translation([0.36, -0.12, -basket.bounds[0, 2]])
    meshes = [pen(radius=0.004, length=0.14, xy=(0.35, 0.12), yaw=0.4), basket,
              pen(radius=0.005, length=0.12, xy=(0.30, 0.30), yaw=-1.2)]
    obs = overhead(meshes, noise=NOISE_STD)
    seg = segment(cfg, obs)
    used = assert_one_instance_each(seg, obs.point_seg)
    assert len(used) == 3
    # The basket's bars are one instance, the floor seen through its open top included.
    inst = seg.instance(next(i for i, k in used.items() if k == 3))
    assert np.ptp(obs.points[inst.points, 2]) > 0.02


def test_library_objects_in_a_mujoco_capture(cfg):
    # The simulator's sensor with its noise model (0.5 mm depth noise, dropouts at depth edges): a wire
    # clip 3-5 mm high, a ring, a basket and two blocks pressed together, one instance each.
    from perception.sensor import DepthSensor
    from robot.world import World

    rng = np.random.default_rng(7)
    objects = []
    for fam, kind, xy in (("small_thin", "clip", (0.30, 0.20)), ("porous", "ring", (0.42, 0.20)),
                          ("porous", "basket", (0.36, -0.05)), ("medium", "block", (0.30, -0.30)),
                          ("medium", "block", (0.30, -0.30))):
        lib = family(fam).sample(rng, f"{kind}_{len(objects)}", kind=kind)
        objects.append((lib.obj, lib.rests[0], xy))
    placed = []
    for k, (obj, R, xy) in enumerate(objects):
        corners = box_corners(local_bounds(obj)) @ R.T
        p = np.array([xy[0], xy[1], 0.0002 - corners[:, 2].min()])
        if k == 4:  # the second block pressed against the first along y
            p[1] += (np.ptp(box_corners(local_bounds(objects[3][0]))[:, 1]) + np.ptp(corners[:, 1])) / 2 + 0.0002
        placed.append(replace(obj, T_world_object=make_T(R, p)))
    world = World.build(cfg, placed)
    with DepthSensor(world, cfg) as sensor:
        cap = sensor.capture(rng=np.random.default_rng(0), noise=True)
    assert cap.noise and not cap.valid.all()
    obs = Observation.from_capture(cap)
    seg = AnalyticScorer(cfg).segment(obs)
    assert seg.method == "depth_edges"
    used = assert_one_instance_each(seg, obs.point_seg, share=0.95)
    assert sorted(used.values()) == [2, 3, 4, 5, 6]
    assert seg.pixel_labels.shape == cap.seg.shape
    assert np.array_equal(seg.labels, seg.pixel_labels[cap.cloud_pixel[:, 0], cap.cloud_pixel[:, 1]])


def test_object_mask_hysteresis_keeps_low_pixels_attached_to_high_ones():
    # A 1-D bump: 5 mm in the middle, 2 mm shoulders; an isolated 2 mm blip is table.
    h = np.array([[0.0, 0.002, 0.005, 0.002, 0.0, 0.002, 0.0]])
    xyz = np.stack([np.arange(7.0)[None] * 0.001, np.zeros((1, 7)), h], axis=-1).astype(np.float32)
    lo, hi = np.array([-1.0, -1.0, -0.01], np.float32), np.array([1.0, 1.0, 0.3], np.float32)
    obj, height = object_mask(xyz, lo, hi, np.array([0, 0, 1], np.float32), np.float32(0.0), 0.004, 0.0015)
    assert obj.tolist() == [[False, True, True, True, False, False, False]]
    assert np.allclose(height, h)


def test_a_bare_table_has_no_instances(cfg):
    # A 2 mm sheet is below the table threshold: nothing rises above the plane.
    obs = overhead([box((0.08, 0.06, 0.002), xy=(0.35, 0.0))], noise=NOISE_STD)
    seg = segment(cfg, obs)
    assert seg.instances == () and np.all(seg.labels == TABLE) and np.all(seg.pixel_labels == TABLE)


def test_scorer_uses_depth_edges_by_default_and_euclidean_without_an_image(cfg):
    assert cfg.proposals.segmentation.method == "depth_edges"
    obs = overhead([box((0.05, 0.04, 0.03), xy=(0.30, 0.2)), box((0.05, 0.04, 0.05), xy=(0.30, 0.245))], noise=NOISE_STD)
    scorer = AnalyticScorer(cfg)
    seg = scorer.segment(obs)
    assert seg.method == "depth_edges" and len(seg.instances) == 2
    assert seg.dense_points is not None and set(np.unique(seg.dense_labels)) <= {0, 1, NOISE}
    bare = scorer.segment(Observation(points=obs.points))
    assert bare.method == "euclidean"
    assert AnalyticScorer(cfg, segmentation="euclidean").segment(obs).method == "euclidean"
    with pytest.raises(ValueError, match="valid: depth_edges, euclidean, oracle"):
        AnalyticScorer(cfg, segmentation="watershed")
    with pytest.raises(ConfigError, match="proposals.segmentation.method.*depth_edges"):
        load_config(overrides={"proposals": {"segmentation": {"method": "watershed"}}})
    with pytest.raises(ConfigError, match="proposals.segmentation.depth_edges.concave_deg"):
        load_config(overrides={"proposals": {"segmentation": {"depth_edges": {"concave_deg": 0.0}}}})


def test_a_few_pixels_in_a_crop_smaller_than_the_lever_are_segmented(cfg):
    """A 2 x 4 crop around a five-pixel fragment (a mission saw one): the pair tests' lever (2 pixels
    of 2.2 mm at this depth) is as long as the crop is high. The shifted images are all fill then,
    and the segmentation labels exactly the object pixels (it used to raise on the slice shapes)."""
    from perception.depth_edges import _shift, segment_image

    a = np.arange(8).reshape(2, 4)
    np.testing.assert_array_equal(_shift(a, 0, 1, -1), [[1, 2, 3, -1], [5, 6, 7, -1]])
    assert (_shift(a, 3, 0, -1) == -1).all() and (_shift(a, 0, -4, -1) == -1).all()
    T = make_T(np.diag([1.0, -1.0, -1.0]), [0.0, 0.0, 1.32])  # looking straight down from 1.32 m
    K = np.array([[600.0, 0.0, 320.0], [0.0, 600.0, 240.0], [0.0, 0.0, 1.0]])
    rows, cols = np.mgrid[0:2, 0:4]
    xyz = np.stack([cols * 0.0022, rows * 0.0022, np.full((2, 4), 0.025)], axis=-1).astype(np.float32)
    obj = np.array([[False, False, True, False], [True, True, True, True]])
    labels, _ = segment_image(xyz, obj, np.where(obj, 0.025, 0.0).astype(np.float32), T, K, cfg.proposals.segmentation.depth_edges)
    assert ((labels >= 0) == obj).all()
