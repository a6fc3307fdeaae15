"""The overhead depth sensor: ideal depth lies on the true surfaces (checked by MuJoCo ray casting,
not by the renderer), camera.json projects world points onto the right pixels, segmentation matches
the rays, the noise model does what it says, and the cloud is the table volume farthest-point sampled."""

import mujoco
import numpy as np
import pytest
from scipy.spatial import cKDTree

from executive.config import load_config
from perception.camera import PinholeCamera
from perception.capture import write_capture
from perception.cloud import farthest_point_indices, table_volume_mask
from perception.noise import depth_edges
from perception.sensor import DepthSensor, segmentation_lut
from robot.scene import build_scene_world, random_scene, settled_scene
from robot.world import OVERHEAD_CAMERA

SEED = 3
W, H = 320, 240
VISIBLE = np.array([1, 1, 1, 0, 0, 0], np.uint8)  # the renderer's default geom groups


@pytest.fixture(scope="module")
def small_cfg():
    return load_config(overrides={"world": {"camera": {"resolution": [W, H]}}})


@pytest.fixture(scope="module")
def world(small_cfg):
    rng = np.random.default_rng(SEED)
    return build_scene_world(small_cfg, random_scene(14, rng, small_cfg), rng)


@pytest.fixture(scope="module")
def sensor(world):
    s = DepthSensor(world)
    yield s
    s.close()


@pytest.fixture(scope="module")
def ideal(sensor):
    return sensor.capture(noise=False)


def mujoco_pixel_rays(world, rows, cols, width, height):
    """World directions (unit) of pixel centres from MuJoCo's own camera model (fovy, square pixels,
    camera looking along its -z with y up), independent of K."""
    m, d = world.model, world.data
    cam = m.camera(OVERHEAD_CAMERA)
    half = np.tan(np.radians(cam.fovy[0]) / 2)
    x = (cols + 0.5 - width / 2) * (2 * half / height)
    y = -(rows + 0.5 - height / 2) * (2 * half / height)
    v_cam = np.stack([x, y, -np.ones_like(x)], axis=-1)
    v = v_cam @ d.cam_xmat[cam.id].reshape(3, 3).T
    return d.cam_xpos[cam.id].copy(), v / np.linalg.norm(v, axis=-1, keepdims=True)


def cast(world, origin, dirs):
    n = len(dirs)
    geomid = np.zeros(n, np.int32)
    dist = np.zeros(n, np.float64)
    mujoco.mj_multiRay(world.model, world.data, origin, np.ascontiguousarray(dirs, np.float64).ravel(), VISIBLE, 1, -1,
                       geomid, dist, None, n, 100.0)
    return dist, geomid


def surface_distance_bound(world, p: np.ndarray, o: np.ndarray) -> float:
    """An upper bound [m] on the distance from point ``p`` to the true surface: the distance to the
    nearest surface point that MuJoCo ray casting finds on rays from the camera ``o`` through ``p``
    and through points 0.25-0.5 mm beside it, and on rays from ``p`` along the surface normal."""
    m, d = world.model, world.data
    u = (p - o) / np.linalg.norm(p - o)
    a = np.cross(u, [1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(u, a)
    rays = [(o, p - o)]
    for r in (0.25e-3, 0.5e-3):
        for ang in np.linspace(0, 2 * np.pi, 8, endpoint=False):
            rays.append((o, p + r * (np.cos(ang) * a + np.sin(ang) * b) - o))
    normal = np.zeros(3)
    if mujoco.mj_ray(m, d, o, u, VISIBLE, 1, -1, np.zeros(1, np.int32), normal) >= 0:
        rays += [(p, normal), (p, -normal)]
    best = np.inf
    for start, direction in rays:
        direction = direction / np.linalg.norm(direction)
        t = mujoco.mj_ray(m, d, start, direction, VISIBLE, 1, -1, np.zeros(1, np.int32), None)
        if t >= 0:
            best = min(best, float(np.linalg.norm(start + t * direction - p)))
    return best


def test_ideal_depth_lies_within_1mm_of_the_true_surface(world, ideal):
    rows, cols = np.nonzero(ideal.valid)
    assert len(rows) > 0.3 * W * H
    p = ideal.xyz_world[rows, cols].astype(np.float64)
    o = ideal.T_world_camera[:3, 3]
    rng_len = np.linalg.norm(p - o, axis=1)
    dist, geomid = cast(world, o, (p - o) / rng_len[:, None])
    # Distance from each point to the surface point its own pixel ray hits (exact for most pixels).
    err = np.where(dist >= 0, np.abs(dist - rng_len), np.inf)
    assert np.mean(err < 1e-3) > 0.999
    # Where the ray grazes a curved side (the renderer draws a faceted cylinder) or runs along a thin
    # bar's edge, bound the distance to the surface by ray casting around the point as well.
    for i in np.flatnonzero(err >= 0.5e-3):
        err[i] = min(err[i], surface_distance_bound(world, p[i], o))
    assert err.max() < 1e-3, f"worst {err.max() * 1000:.2f} mm at pixel {rows[err.argmax()], cols[err.argmax()]}"
    # The check tells depth (camera z) from ray length: the two differ by centimetres off-centre.
    assert np.max(rng_len - ideal.depth[rows, cols]) > 0.02
    # Invalid pixels see nothing nearer than the sensor's far limit.
    rows_i, cols_i = np.nonzero(~ideal.valid)
    if len(rows_i):
        o2, dirs = mujoco_pixel_rays(world, rows_i, cols_i, W, H)
        dist_i, _ = cast(world, o2, dirs)
        z = dist_i * -(dirs @ world.data.cam_xmat[world.model.camera(OVERHEAD_CAMERA).id].reshape(3, 3)[:, 2])
        far = world.cfg.world.camera.far
        assert np.all((dist_i < 0) | (z > far - 1e-3))


def test_camera_json_projects_world_points_onto_their_pixels(world, ideal, tmp_path):
    write_capture(ideal, tmp_path)
    cam = PinholeCamera.load(tmp_path / "camera.json")
    assert (cam.width, cam.height) == (W, H)
    rng = np.random.default_rng(0)
    rows, cols = rng.integers(0, H, 2000), rng.integers(0, W, 2000)
    o, dirs = mujoco_pixel_rays(world, rows, cols, W, H)
    dist, geomid = cast(world, o, dirs)
    hit = dist > 0
    p = o + dirs[hit] * dist[hit, None]  # surface points seen through those pixel centres
    uv, z = cam.project(p)
    np.testing.assert_allclose(uv[:, 0], cols[hit], atol=1e-6)
    np.testing.assert_allclose(uv[:, 1], rows[hit], atol=1e-6)
    r2, c2 = cam.pixel_of(p)
    assert np.array_equal(r2, rows[hit]) and np.array_equal(c2, cols[hit])
    # The depth image agrees with those points' camera z, and seg with the geoms the rays hit.
    ok = ideal.valid[rows[hit], cols[hit]]
    np.testing.assert_allclose(ideal.depth[rows[hit], cols[hit]][ok], z[ok], atol=1e-3)
    lut = segmentation_lut(world)
    agree = ideal.seg[rows[hit], cols[hit]] == lut[geomid[hit]]
    assert agree.mean() > 0.995, agree.mean()


def test_camera_frame_is_opencv_looking_down_with_image_x_along_world_minus_y(ideal):
    R = ideal.T_world_camera[:3, :3]
    np.testing.assert_allclose(R[:, 2], [0, 0, -1], atol=1e-9)  # optical axis down
    np.testing.assert_allclose(R[:, 0], [0, -1, 0], atol=1e-9)  # image x along world -y
    np.testing.assert_allclose(R[:, 1], [-1, 0, 0], atol=1e-9)  # image y (down) toward the robot
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    K = ideal.K
    assert K[0, 0] == K[1, 1] and K[0, 2] == (W - 1) / 2 and K[1, 2] == (H - 1) / 2


def test_capture_holds_the_contract(world, ideal):
    c = ideal
    assert c.depth.shape == (H, W) and c.depth.dtype == np.float32
    assert c.xyz_world.shape == (H, W, 3) and c.xyz_world.dtype == np.float32
    assert c.seg.dtype == np.int32 and c.valid.dtype == bool
    assert np.all(c.depth[~c.valid] == 0) and np.all(c.depth[c.valid] > 0)
    assert np.all(np.isnan(c.xyz_world[~c.valid])) and np.all(np.isfinite(c.xyz_world[c.valid]))
    ids = set(np.unique(c.seg).tolist())
    n = len(world.objects)
    assert {0, 1} <= ids and ids <= set(range(n + 2))
    assert len(ids - {0, 1}) >= n - 2  # nearly every object is seen (one may hide under another)
    for rec in world.objects.values():
        assert rec.seg_id == 2 + list(world.objects).index(rec.name)
    # The cloud: table-volume points of the image, at their pixels.
    assert c.cloud.dtype == np.float32 and c.cloud.shape[1] == 3 and c.cloud_pixel.shape == (len(c.cloud), 2)
    np.testing.assert_array_equal(c.xyz_world[c.cloud_pixel[:, 0], c.cloud_pixel[:, 1]], c.cloud)
    assert table_volume_mask(c.cloud, world.cfg.world.table, world.cfg.sensor.crop_z, world.cfg.sensor.crop_margin).all()
    in_volume = c.valid & table_volume_mask(c.xyz_world, world.cfg.world.table, world.cfg.sensor.crop_z, world.cfg.sensor.crop_margin)
    assert len(c.cloud) == min(in_volume.sum(), world.cfg.sensor.cloud_points)
    assert set(np.unique(c.cloud_seg).tolist()) <= ids


def test_same_seed_same_images(small_cfg, sensor, ideal):
    a = sensor.capture(rng=np.random.default_rng(5))
    b = sensor.capture(rng=np.random.default_rng(5))
    c = sensor.capture(rng=np.random.default_rng(6))
    assert a.noise and np.array_equal(a.depth, b.depth) and np.array_equal(a.cloud, b.cloud)
    assert not np.array_equal(a.depth, c.depth)
    # A world built again from the same seed renders the same images.
    rng = np.random.default_rng(SEED)
    world2 = build_scene_world(small_cfg, random_scene(14, rng, small_cfg), rng)
    with DepthSensor(world2) as s2:
        again = s2.capture(noise=False)
    assert np.array_equal(again.depth, ideal.depth) and np.array_equal(again.seg, ideal.seg)
    np.testing.assert_array_equal(again.cloud, ideal.cloud)


def test_depth_alone_is_the_depth_of_a_full_render(sensor):
    """Perceive's settle frames render depth only; it is the same image as a full render's."""
    depth, seg = sensor.render()
    alone = sensor.render_depth()
    assert alone.dtype == depth.dtype and np.array_equal(alone, depth)
    depth2, seg2 = sensor.render()  # the renderer is left as it was: segmentation comes back with the next render
    assert np.array_equal(depth2, depth) and np.array_equal(seg2, seg)


def test_noise_model(sensor, ideal):
    cfg = sensor.cfg.world.camera.noise
    noisy = sensor.capture(rng=np.random.default_rng(1), noise=True)
    assert not (noisy.valid & ~ideal.valid).any()  # nothing invalid becomes valid
    lost = ideal.valid & ~noisy.valid
    edges = depth_edges(ideal.depth, ideal.valid, cfg.edge_threshold)
    assert not (lost & ~edges).any(), "dropouts only at depth edges"
    assert abs(lost.sum() / edges.sum() - cfg.edge_dropout) < 0.05
    both = noisy.valid & ideal.valid
    diff = (noisy.depth - ideal.depth)[both]
    q = cfg.quantization
    expected = np.sqrt(cfg.depth_std ** 2 + q ** 2 / 12)
    assert abs(diff.std() - expected) < 0.1 * expected and abs(diff.mean()) < 0.1 * expected
    steps = noisy.depth[both].astype(np.float64) / q
    assert np.abs(steps - np.round(steps)).max() < 1e-2  # multiples of the step (float32 rounding)
    # The off switch gives the ideal depth exactly.
    off = sensor.capture(rng=np.random.default_rng(1), noise=False)
    assert np.array_equal(off.depth, ideal.depth)


def test_full_resolution_cloud_is_16384_farthest_points_of_the_table_volume(world):
    cfg = load_config()
    full = build_scene_world(cfg, settled_scene(world))  # the same objects, at full resolution
    with DepthSensor(full) as s:
        c = s.capture(noise=False)
    assert (c.width, c.height) == tuple(cfg.world.camera.resolution)
    assert c.cloud.shape == (16384, 3)
    assert len(np.unique(c.cloud_pixel, axis=0)) == 16384
    volume = c.xyz_world[c.valid & table_volume_mask(c.xyz_world, cfg.world.table, cfg.sensor.crop_z)]
    assert len(volume) > 5 * 16384
    # Farthest point sampling covers the volume far better than a random subset of the same size.
    cover_fps = cKDTree(c.cloud).query(volume)[0].max()
    random = volume[np.random.default_rng(0).choice(len(volume), 16384, replace=False)]
    cover_random = cKDTree(random).query(volume)[0].max()
    assert cover_fps < 0.6 * cover_random, (cover_fps, cover_random)
    assert cfg.sensor.fps_input_stride == 1 and not np.all(c.cloud_pixel % 2 == 0)
    # Drawn from every 2nd row and column (sensor.fps_input_stride 2) it is as many points, but what
    # lies between the grid's pixels (a 3 mm wire is two pixels wide) may be missed: the largest gap
    # to the volume's pixels grows (here 4.2 -> 8.8 mm). Why the default draws from every pixel.
    strided = load_config(overrides={"sensor": {"fps_input_stride": 2}})
    with DepthSensor(full, strided) as s:
        c2 = s.capture(noise=False)
    assert c2.cloud.shape == (16384, 3) and np.all(c2.cloud_pixel % 2 == 0)
    cover_strided = cKDTree(c2.cloud).query(volume)[0].max()
    assert cover_strided > 1.2 * cover_fps, (cover_strided, cover_fps)


def test_a_capture_without_object_ids_is_the_same_capture_less_its_seg(sensor, ideal):
    """The mission's scorers do not read the simulator's ids (only the oracle segmentation does): a
    capture without them has the same depth and cloud, and says so when its ids are asked for."""
    bare = sensor.capture(noise=False, object_ids=False)
    assert bare.seg is None
    assert np.array_equal(bare.depth, ideal.depth) and np.array_equal(bare.cloud, ideal.cloud)
    np.testing.assert_array_equal(bare.cloud_pixel, ideal.cloud_pixel)
    with pytest.raises(ValueError, match="object ids"):
        bare.cloud_seg


def test_farthest_point_sampling_matches_exact_fps_coverage():
    pts = np.random.default_rng(0).random((4000, 3)).astype(np.float32)
    idx = farthest_point_indices(pts, 150)
    assert len(set(idx.tolist())) == 150 and np.all(np.diff(idx) > 0)
    chosen, d = [0], np.linalg.norm(pts - pts[0], axis=1)  # exact FPS, brute force
    for _ in range(149):
        chosen.append(int(np.argmax(d)))
        d = np.minimum(d, np.linalg.norm(pts - pts[chosen[-1]], axis=1))
    cover = cKDTree(pts[idx]).query(pts)[0].max()
    exact = cKDTree(pts[chosen]).query(pts)[0].max()
    assert cover < 1.05 * exact
    assert np.array_equal(farthest_point_indices(pts[:100], 150), np.arange(100))


def test_spheres_in_view_of_a_box_are_those_in_the_hull_of_the_camera_and_the_box():
    # Camera 1 m above the centre of a 0.2 x 0.2 x 0.1 m box, looking down (OpenCV axes: z down).
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = [0.0, 0.0, 1.0]
    cam = PinholeCamera(640, 480, np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]]), T)
    lo, hi = (-0.1, -0.1, 0.0), (0.1, 0.1, 0.1)
    # The hull's half-width at height 0.6 m: 0.1 * (1 - 0.6) / (1 - 0.1) = 0.0444 m.
    centres = np.array([[0.0, 0.0, 0.5],     # between the camera and the box
                        [0.5, 0.0, 0.05],    # beside the box, in the camera's image but hiding nothing
                        [0.06, 0.0, 0.6],    # 15.6 mm outside the hull's side face (its normal tilts) ...
                        [0.06, 0.0, 0.6],    # ... reached with a 20 mm radius
                        [0.16, 0.0, 0.05],   # touching the box's side
                        [0.0, 0.0, 1.2]])    # behind the camera
    radii = np.array([0.01, 0.01, 0.01, 0.02, 0.07, 0.01])
    assert cam.spheres_in_view_of_box(centres, radii, lo, hi).tolist() == [True, False, False, True, True, False]
    # The whole image frustum holds the second sphere: the box test is the narrower one.
    assert cam.spheres_in_view(centres[1:2], radii[1:2]).tolist() == [True]


def test_the_cloud_holds_what_overhangs_the_table_edge_within_the_crop_margin(small_cfg):
    """An object lying over the table's near edge (a suction dropped on the way to the bin leaves one
    there) is in the cloud out to ``sensor.crop_margin`` beyond the edge: cropped at the edge, the
    gripper planned on the part over the table alone and its pads landed on the rest, four times
    (eight-object seed 101). The robot's bins lie farther out than the default margin."""
    import dataclasses

    from perception.capture import SEG_FIRST_OBJECT
    from robot.objects import SceneObject
    from robot.scene import Scene, compile_scene_world
    from robot.transforms import make_T

    x0 = small_cfg.world.table.x_range[0]
    box = SceneObject("edge_box", "box", (0.06, 0.04, 0.04), make_T(None, [x0 + 0.01, 0.10, 0.02]))
    world = compile_scene_world(small_cfg, Scene((box,)))
    xs = {}
    for margin in (0.0, small_cfg.sensor.crop_margin):
        cfg = dataclasses.replace(small_cfg, sensor=dataclasses.replace(small_cfg.sensor, crop_margin=margin))
        with DepthSensor(world, cfg) as s:
            c = s.capture(noise=False)
        on_box = c.seg[c.cloud_pixel[:, 0], c.cloud_pixel[:, 1]] == SEG_FIRST_OBJECT
        xs[margin] = c.cloud[on_box, 0]
    assert small_cfg.sensor.crop_margin >= 0.02
    assert xs[0.0].min() >= x0 - 1e-6  # cropped at the edge: the overhanging 2 cm is not seen
    assert xs[small_cfg.sensor.crop_margin].min() < x0 - 0.015  # seen out to the box's end
    # The bins' walls (x <= 0.124 m) stay out of the table volume.
    assert small_cfg.sensor.crop_margin < x0 - 0.125
