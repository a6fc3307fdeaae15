"""The data set builder behind ``pgs dataset``: random settled scenes, noisy captures, dense labels.

Per scene (seed ``s`` drawn from the data set's seed and the scene index):

1. ``robot.scene.random_scene`` with an object count drawn from ``network.dataset.objects``, dropped
   and settled in MuJoCo (``build_scene_world``);
2. one capture of the overhead depth sensor with its noise model (``network.dataset.noise``);
3. the objects' surfaces as the camera sees them (every visible geom, world frame, from the compiled
   model) give dense grasp and suction labels (``perception.labels``, projected on the visible cloud);
   a suction target's score is its seal score times the wrench score of ``.ground_truth`` (the
   quality ``pgs eval`` measures; ``network.dataset.suction_wrench``), its positivity the seal alone
   (seal > ``proposals.suction.threshold``); the instance masks are the sensor's ``seg`` image, each
   object's centre the mean of its pixels' points (what the U-Net's centre votes aim at);
4. written as ``<split>/scene_<index>.npz`` in the sample format (``perception.pgsnet.dataset``), and
   ``<split>/scene_<index>.truth`` (an ``.npz`` archive under another suffix, so sample globs skip it):
   the meshes, porosity, masses and centres of mass, the camera — what ``pgs eval`` checks
   predictions against.

The split is by seed: a scene is a test scene when ``crc32(seed) mod 10,000`` falls below
``test_fraction x 10,000`` (stable when the data set grows). ``manifest.json`` records the generator
version, a hash of the settings that shape the data, the seeds and counts. A build resumes: scenes
whose two files exist are skipped (files are written atomically).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import time
import zlib
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from executive.config import PgsConfig, to_dict

from .dataset import FORMAT_VERSION, sample_from_labels, write_sample
from .ground_truth import wrench_scores

#: Bumped whenever the builder's output changes for the same settings and seeds.
GENERATOR_VERSION = 1
MANIFEST = "manifest.json"
SPLITS = ("train", "test")
TRUTH_SUFFIX = ".truth"
#: The config sections whose values shape the data (hashed into the manifest).
DATA_SECTIONS = ("robot", "world", "sensor", "scene", "proposals")
#: Sub-sections of those that shape no label (the data set has no push labels): left out of the hash.
UNHASHED = {"proposals": ("push",)}


class DatasetError(ValueError):
    """A data set cannot be built or read as asked; the message is one line."""


# ------------------------------------------------------------------------------------------------
# Seeds, splits, names
# ------------------------------------------------------------------------------------------------
def scene_seed(seed: int, index: int) -> int:
    """The seed of scene ``index`` of a data set with seed ``seed`` (a 63-bit integer)."""
    return int(np.random.SeedSequence(entropy=int(seed), spawn_key=(int(index),)).generate_state(2, np.uint64)[0] >> np.uint64(1))


def split_of(seed: int, test_fraction: float) -> str:
    """``"test"`` for the scenes whose seed hashes into the ``test_fraction`` share, else ``"train"``."""
    return "test" if zlib.crc32(str(int(seed)).encode()) % 10000 < round(test_fraction * 10000) else "train"


def scene_name(index: int) -> str:
    return f"scene_{index:05d}"


def config_hash(cfg: PgsConfig) -> str:
    """sha256 (first 16 hex digits) of the settings that shape the data: the robot, world, sensor,
    scene and proposals (labels; not the push rules) sections and ``network.dataset``."""
    data = {k: to_dict(getattr(cfg, k)) for k in DATA_SECTIONS}
    for k, subs in UNHASHED.items():
        for sub in subs:
            data[k].pop(sub, None)
    data["network.dataset"] = to_dict(cfg.network.dataset)
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


# ------------------------------------------------------------------------------------------------
# One scene
# ------------------------------------------------------------------------------------------------
def object_meshes(world) -> list:
    """Per object of ``world`` (scene order), one trimesh of its visible geoms in the world frame [m]:
    the surfaces the depth camera renders (mesh assets as compiled, primitives tessellated)."""
    import mujoco
    import trimesh

    from robot.objects import VISIBLE_GROUP

    m, d = world.model, world.data
    mujoco.mj_forward(m, d)
    out = []
    for rec in sorted(world.objects.values(), key=lambda r: r.index):
        bid = m.body(rec.body).id
        parts = []
        for g in np.flatnonzero(m.geom_bodyid == bid):
            if m.geom_group[g] != VISIBLE_GROUP:
                continue
            kind, s = m.geom_type[g], m.geom_size[g]
            if kind == mujoco.mjtGeom.mjGEOM_MESH:
                k = m.geom_dataid[g]
                v = m.mesh_vert[m.mesh_vertadr[k]:m.mesh_vertadr[k] + m.mesh_vertnum[k]]
                f = m.mesh_face[m.mesh_faceadr[k]:m.mesh_faceadr[k] + m.mesh_facenum[k]]
                mesh = trimesh.Trimesh(np.asarray(v, float), np.asarray(f, int), process=False)
            elif kind == mujoco.mjtGeom.mjGEOM_BOX:
                mesh = trimesh.creation.box(extents=2 * s)
            elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
                mesh = trimesh.creation.cylinder(radius=s[0], height=2 * s[1], sections=48)
            elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
                mesh = trimesh.creation.capsule(radius=s[0], height=2 * s[1], count=[24, 24])
            elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
                mesh = trimesh.creation.icosphere(3, radius=s[0])
            else:
                raise DatasetError(f"object {rec.name}: geom type {kind} is not supported by the builder")
            T = np.eye(4)
            T[:3, :3] = d.geom_xmat[g].reshape(3, 3)
            T[:3, 3] = d.geom_xpos[g]
            mesh.apply_transform(T)
            parts.append(mesh)
        out.append(trimesh.util.concatenate(parts) if len(parts) > 1 else parts[0])
    return out


def _fill_poses(T: np.ndarray, points: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """Poses (N, 4, 4) with the rows that are not ``ok`` replaced by a top-down frame at the point
    (the sample format needs finite values; non-positive targets are ignored)."""
    out = np.array(T, dtype=np.float64)
    bad = ~ok | ~np.isfinite(out).all(axis=(1, 2))
    out[bad] = np.diag([1.0, -1.0, -1.0, 1.0])
    out[bad, :3, 3] = points[bad]
    return out


def build_scene(cfg: PgsConfig, seed: int) -> tuple[dict, dict, dict]:
    """(sample arrays, truth arrays, info) of the scene with ``seed`` (see the module doc)."""
    from perception.geometry import frames_from_axes, orthonormal_basis
    from perception.labels import grasp_labels, suction_labels
    from perception.sensor import DepthSensor
    from perception.tool_geometry import gripper_geometry, suction_geometry
    from robot.scene import build_scene_world, random_scene

    t0 = time.perf_counter()
    dcfg = cfg.network.dataset
    rng = np.random.default_rng(seed)
    n_obj = int(rng.integers(dcfg.objects[0], dcfg.objects[1] + 1))
    scene = random_scene(n_obj, rng, cfg)
    world = build_scene_world(cfg, scene, rng)
    with DepthSensor(world, cfg) as sensor:
        cap = sensor.capture(rng, noise=dcfg.noise)
    meshes = object_meshes(world)
    records = sorted(world.objects.values(), key=lambda r: r.index)
    cloud = np.asarray(cap.cloud, dtype=np.float64)
    seg_pts = cap.seg[cap.cloud_pixel[:, 0], cap.cloud_pixel[:, 1]]
    point_object = np.where(seg_pts >= 2, seg_pts - 2, -1)
    eye = [np.eye(4)] * len(meshes)
    gl = grasp_labels(meshes, eye, cloud, point_object, cfg.proposals, gripper_geometry(), rng, visible_only=True)
    sl = suction_labels(meshes, eye, cloud, point_object, cfg.proposals, suction_geometry(cfg.robot.suction_cup_radius), rng,
                        porous=[r.porous for r in records], visible_only=True)
    g_pos = gl.score > 0
    s_pos = sl.positive & np.isfinite(sl.approach).all(axis=1)
    app = np.where(np.isfinite(sl.approach), sl.approach, [0.0, 0.0, -1.0])
    m, d = world.model, world.data
    bodies = [m.body(r.body).id for r in records]
    mass = np.array([m.body_subtreemass[b] for b in bodies], dtype=np.float64)
    com = np.array([d.xipos[b] for b in bodies], dtype=np.float64).reshape(-1, 3)
    s_score = np.asarray(sl.score, dtype=np.float64).copy()
    if dcfg.suction_wrench and s_pos.any():  # SuctionNet's quality: seal x wrench (what pgs eval measures)
        k = point_object[s_pos]
        s_score[s_pos] *= wrench_scores(cloud[s_pos], app[s_pos], mass[k], com[k], cfg.robot.suction_hold_force,
                                        cfg.robot.suction_cup_radius)
    e1, e2 = orthonormal_basis(app)
    s_pose = frames_from_axes(e1, e2, app, cloud)
    # each object's centre: the mean of its pixels' points (what the centre votes aim at)
    xyz, valid = cap.xyz_world, cap.valid
    centers = np.zeros((len(meshes), 3))
    for k, mesh in enumerate(meshes):
        mine = valid & (cap.seg == k + 2)
        centers[k] = xyz[mine].mean(axis=0) if mine.any() else mesh.centroid
    sample = sample_from_labels(
        cloud.astype(np.float32), g_pos, _fill_poses(gl.T_world_tcp, cloud, g_pos), np.nan_to_num(gl.width), gl.score,
        s_pos, _fill_poses(s_pose, cloud, s_pos), s_score, xyz, valid, cap.seg,
        centers, cloud_pixel=cap.cloud_pixel)
    nv = np.array([len(x.vertices) for x in meshes], dtype=np.int64)
    nf = np.array([len(x.faces) for x in meshes], dtype=np.int64)
    truth = {
        "generator_version": np.asarray(GENERATOR_VERSION), "seed": np.asarray(seed, dtype=np.int64),
        "vertices": np.concatenate([x.vertices for x in meshes]).astype(np.float64),
        "faces": np.concatenate([x.faces for x in meshes]).astype(np.int64),
        "vertex_counts": nv, "face_counts": nf,
        "porous": np.array([r.porous for r in records], dtype=bool),
        "mass": mass, "com": com,
        "K": np.asarray(cap.K, dtype=np.float64), "T_world_camera": np.asarray(cap.T_world_camera, dtype=np.float64),
        "families": np.array([r.family for r in records]),
    }
    info = {"seed": int(seed), "objects": n_obj, "points": int(len(cloud)), "object_points": int((point_object >= 0).sum()),
            "grasp_positive": int(g_pos.sum()), "suction_positive": int(s_pos.sum()), "mesh_grasps": int(len(gl.grasps)),
            "seconds": round(time.perf_counter() - t0, 2)}
    return sample, truth, info


@dataclass(frozen=True)
class SceneTruth:
    """What ``pgs eval`` checks against: per object a world-frame trimesh, porosity, mass [kg] and
    centre of mass [m]; the camera ``K`` (3, 3) and ``T_world_camera`` (4, 4)."""

    meshes: list
    porous: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    K: np.ndarray
    T_world_camera: np.ndarray
    seed: int


def truth_path(sample_path: str | Path) -> Path:
    p = Path(sample_path)
    return p.with_suffix(TRUTH_SUFFIX)


def write_truth(path: str | Path, arrays: dict) -> Path:
    """Write a truth archive atomically (``.partial`` then renamed)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".partial")
    with open(tmp, "wb") as f:
        np.savez_compressed(f, **arrays)
    os.replace(tmp, path)
    return path


def read_truth(path: str | Path) -> SceneTruth:
    import trimesh

    try:
        with np.load(path) as z:
            a = {k: z[k] for k in z.files}
        vs = np.split(a["vertices"], np.cumsum(a["vertex_counts"])[:-1])
        fs = np.split(a["faces"], np.cumsum(a["face_counts"])[:-1])
    except (OSError, ValueError, KeyError) as e:
        raise DatasetError(f"{path}: cannot read the scene truth ({e})") from None
    meshes = [trimesh.Trimesh(v, f, process=False) for v, f in zip(vs, fs)]
    return SceneTruth(meshes, a["porous"].astype(bool), a["mass"], a["com"].reshape(-1, 3), a["K"], a["T_world_camera"],
                      int(a["seed"]))


def _build_one(cfg: PgsConfig, out_dir: str, index: int, seed: int, split: str) -> dict:
    """Worker: build scene ``index`` and write its two files; returns its manifest entry."""
    sample, truth, info = build_scene(cfg, seed)
    base = Path(out_dir) / split / scene_name(index)
    write_truth(truth_path(base.with_suffix(".npz")), truth)
    write_sample(base.with_suffix(".npz"), sample)
    return {"index": index, "split": split, "file": f"{split}/{scene_name(index)}.npz", **info}


def _worker_init() -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")


# ------------------------------------------------------------------------------------------------
# The data set
# ------------------------------------------------------------------------------------------------
def read_manifest(data_dir: str | Path) -> dict | None:
    path = Path(data_dir) / MANIFEST
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise DatasetError(f"{path}: cannot read the manifest ({e})") from None


def _write_manifest(out_dir: Path, manifest: dict) -> None:
    path = out_dir / MANIFEST
    tmp = path.with_name(MANIFEST + ".partial")
    tmp.write_text(json.dumps(manifest, indent=1) + "\n")
    os.replace(tmp, path)


def build_dataset(cfg: PgsConfig, out_dir: str | Path, scenes: int, seed: int = 0, workers: int = 1,
                  objects: tuple[int, int] | None = None, progress: bool = True) -> dict:
    """Build (or resume) a data set of ``scenes`` scenes under ``out_dir``; returns the manifest.

    ``objects``: [min, max] objects per scene (default ``network.dataset.objects``); ``workers``:
    processes building scenes in parallel. Raises :class:`DatasetError` when ``out_dir`` holds a data
    set of other settings, seed or generator version.
    """
    if scenes < 1:
        raise DatasetError(f"scenes must be at least 1, got {scenes}")
    if workers < 1:
        raise DatasetError(f"workers must be at least 1, got {workers}")
    if objects is not None:
        cfg = dataclasses.replace(cfg, network=dataclasses.replace(
            cfg.network, dataset=dataclasses.replace(cfg.network.dataset, objects=tuple(int(v) for v in objects))))
    dcfg = cfg.network.dataset
    out_dir = Path(out_dir)
    chash = config_hash(cfg)
    old = read_manifest(out_dir)
    if old is not None:
        for key, want in (("generator_version", GENERATOR_VERSION), ("config_hash", chash), ("seed", int(seed))):
            if old.get(key) != want:
                raise DatasetError(f"{out_dir} holds a data set with {key} {old.get(key)!r}, not {want!r} "
                                   "(use another --out, or the same settings to resume)")
    entries = {int(e["index"]): e for e in (old or {}).get("scenes", [])}
    todo = []
    for i in range(scenes):
        s = scene_seed(seed, i)
        split = split_of(s, dcfg.test_fraction)
        base = out_dir / split / scene_name(i)
        done = base.with_suffix(".npz").exists() and truth_path(base.with_suffix(".npz")).exists()
        if done and i in entries:
            continue
        if done:  # files written but the manifest not updated (an interrupted run): rebuild the entry
            entries[i] = {"index": i, "split": split, "file": f"{split}/{scene_name(i)}.npz", "seed": s}
            continue
        todo.append((i, s, split))
    manifest = {
        "generator_version": GENERATOR_VERSION, "format_version": FORMAT_VERSION, "config_hash": chash,
        "seed": int(seed), "dataset": to_dict(dcfg),
        "camera": {"resolution": list(cfg.world.camera.resolution), "cloud_points": cfg.sensor.cloud_points},
        "split_rule": f"test when crc32(str(seed)) % 10000 < {round(dcfg.test_fraction * 10000)}",
    }

    def finish(complete: bool) -> dict:
        ordered = [entries[i] for i in sorted(entries)]
        counts = {sp: sum(1 for e in ordered if e["split"] == sp) for sp in SPLITS}
        requested = int(max(scenes, (old or {}).get("scenes_requested", 0)))  # a smaller N does not shrink the set
        manifest.update(scenes_requested=requested, complete=complete and all(i in entries for i in range(requested)),
                        counts=counts, scenes=ordered)
        out_dir.mkdir(parents=True, exist_ok=True)
        _write_manifest(out_dir, manifest)
        return manifest

    finish(not todo)
    if not todo:
        return manifest
    from tqdm import tqdm

    bar = tqdm(total=scenes, initial=scenes - len(todo), desc="pgs dataset", unit="scene", disable=not progress,
               dynamic_ncols=True)
    try:
        if workers == 1:
            for i, s, split in todo:
                entries[i] = _build_one(cfg, str(out_dir), i, s, split)
                _progress(bar, entries[i])
                finish(False)
        else:
            with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"), initializer=_worker_init) as pool:
                futures = [pool.submit(_build_one, cfg, str(out_dir), i, s, split) for i, s, split in todo]
                for fut in as_completed(futures):
                    e = fut.result()
                    entries[e["index"]] = e
                    _progress(bar, e)
                    finish(False)
    finally:
        bar.close()
    return finish(True)


def _progress(bar, e: dict) -> None:
    bar.update(1)
    bar.set_postfix_str(f"{e['file']}: {e.get('objects')} objects, {e.get('grasp_positive')} grasp / "
                        f"{e.get('suction_positive')} suction points, {e.get('seconds')} s")


def split_samples(data_dir: str | Path, split: str) -> list[Path]:
    """The sample files of one split of a built data set (``train`` | ``test``), by scene index."""
    if split not in SPLITS:
        raise DatasetError(f"split {split!r} is not valid (valid: {', '.join(SPLITS)})")
    files = sorted((Path(data_dir) / split).glob("scene_*.npz"))
    return files
