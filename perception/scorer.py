"""One interface for action proposals: a :class:`Scorer` turns an observation into :class:`Proposals`.

:class:`AnalyticScorer` is the model-free baseline (and the stand-in until the learned PGS network
exists): instance segmentation (perception.segmentation), PCA normals (perception.normals), antipodal
grasps (perception.grasp_proposals), seal-score suctions (perception.suction_proposals) and, given a
reach test, rule-based pushes (perception.push_proposals). A learned scorer implements the same
``score`` and returns the same :class:`Proposals`, so the behavior tree and ``pgs propose`` do not
change.

``proposals.json`` (INTERFACES.md) is written by :meth:`Proposals.to_json`::

    {"grasps": [{"pose", "width", "score"}], "suctions": [{"pose", "score"}],
     "instances": [{"id", "centroid", "points"}], "pushes": [{"arm", "object", "start", "end", "score"}]}

with every pose a TCP target in world ``{xyz, rpy}``; optional extension fields (docs/proposals.md):
grasps ``contact_width``, ``object``; suctions ``object``, ``point``; pushes ``target_arm``,
``direction``, ``stroke``, ``reaches``, ``world`` (x1, y1, x2, y2), ``image`` (x, y, theta, d) or
null; top level ``segmentation``, ``suction_method``, ``num_points``, ``timing_ms``.
"""

from __future__ import annotations

import dataclasses
import json
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from executive.config import PgsConfig
from perception.grasp_proposals import GraspProposals, propose_grasps
from perception.normals import estimate_normals
from perception.observation import Observation
from perception.push_proposals import DeferredPushes, PushProposal, fixture_points, propose_pushes, push_tool
from perception.depth_edges import depth_edge_segmentation
from perception.segmentation import TABLE, Instance, Segmentation, euclidean_segmentation, oracle_segmentation
from perception.suction_proposals import SuctionProposals, propose_suctions
from perception.tool_geometry import gripper_geometry, suction_geometry
from robot.transforms import T_to_pose, pose_to_T

Reachable = Callable[[str, np.ndarray], np.ndarray]
#: The instance segmentations a scorer can use (``proposals.segmentation.method``).
SEGMENTATION_METHODS = ("depth_edges", "euclidean", "oracle")


@dataclass(frozen=True)
class Proposals:
    """Everything a scorer proposes for one observation (arrays in world, poses ``T_world_tcp``).

    ``point_suction_score`` (N,) and ``normals`` (N, 3) are per cloud point (empty when read back from
    a file); ``timings_ms`` per stage.
    """

    grasps: GraspProposals
    suctions: SuctionProposals
    segmentation: Segmentation
    pushes: Sequence[PushProposal]  # a DeferredPushes from the scorers: made when first read
    point_suction_score: np.ndarray = field(default_factory=lambda: np.zeros(0))
    normals: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    timings_ms: dict[str, float] = field(default_factory=dict)
    suction_method: str = "seal"

    @property
    def instances(self) -> tuple[Instance, ...]:
        return self.segmentation.instances

    def to_json(self) -> dict:
        """The ``proposals.json`` document (INTERFACES.md, plus the optional fields in the module doc)."""
        g, s = self.grasps, self.suctions
        return {
            "grasps": [
                {"pose": T_to_pose(g.T_world_tcp[i]), "width": round(float(g.width[i]), 6), "score": round(float(g.score[i]), 6),
                 "contact_width": round(float(g.contact_width[i]), 6), "object": int(g.instance[i])}
                for i in range(len(g))
            ],
            "suctions": [
                {"pose": T_to_pose(s.T_world_tcp[i]), "score": round(float(s.score[i]), 6), "object": int(s.instance[i]),
                 "point": int(s.point_index[i])}
                for i in range(len(s))
            ],
            "instances": [
                {"id": int(inst.id), "centroid": [round(float(v), 6) for v in inst.centroid], "points": [int(k) for k in inst.points]}
                for inst in self.instances
            ],
            "pushes": [
                {"arm": p.arm, "object": int(p.object), "start": T_to_pose(p.T_start), "end": T_to_pose(p.T_end),
                 "score": round(float(p.score), 6), "target_arm": p.target_arm,
                 "direction": [round(float(v), 6) for v in p.direction], "stroke": round(float(p.stroke), 6),
                 "reaches": bool(p.reaches), "world": [round(v, 6) for v in p.world],
                 "image": None if p.image is None else [round(float(v), 4) for v in p.image]}
                for p in self.pushes
            ],
            "segmentation": self.segmentation.method,
            "suction_method": self.suction_method,
            "num_points": int(len(self.segmentation.labels)),
            "timing_ms": {k: round(float(v), 2) for k, v in self.timings_ms.items()},
        }

    def write_json(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_json(), indent=1))
        return path

    @classmethod
    def from_json(cls, data: dict) -> "Proposals":
        """Read a ``proposals.json`` document back (per-point arrays and labels are not in the file:
        the segmentation's labels are rebuilt from the instances' point lists)."""
        grasps = data.get("grasps", [])
        g = GraspProposals(
            np.array([pose_to_T(x["pose"]) for x in grasps]).reshape(-1, 4, 4),
            np.array([x["width"] for x in grasps], dtype=float),
            np.array([x.get("contact_width", x["width"]) for x in grasps], dtype=float),
            np.array([x["score"] for x in grasps], dtype=float),
            np.array([x.get("object", -1) for x in grasps], dtype=int),
            np.full((len(grasps), 2, 3), np.nan),
        )
        sucs = data.get("suctions", [])
        s = SuctionProposals(
            np.array([pose_to_T(x["pose"]) for x in sucs]).reshape(-1, 4, 4),
            np.array([x["score"] for x in sucs], dtype=float),
            np.array([x.get("object", -1) for x in sucs], dtype=int),
            np.array([x.get("point", -1) for x in sucs], dtype=int),
        )
        insts = tuple(Instance(int(x["id"]), np.asarray(x["centroid"], dtype=float), np.asarray(x["points"], dtype=int))
                      for x in data.get("instances", []))
        n = int(data.get("num_points", max([int(i.points.max()) + 1 for i in insts if len(i.points)], default=0)))
        labels = np.full(n, -1, dtype=np.int64)
        for inst in insts:
            labels[inst.points] = inst.id
        seg = Segmentation(insts, labels, np.array([0.0, 0.0, 1.0]), 0.0, data.get("segmentation", "euclidean"))
        pushes = tuple(
            PushProposal(p["arm"], int(p["object"]), pose_to_T(p["start"]), pose_to_T(p["end"]),
                         np.asarray(p.get("direction", [1.0, 0.0]), dtype=float), float(p.get("stroke", 0.0)), float(p["score"]),
                         p.get("target_arm", p["arm"]), bool(p.get("reaches", True)),
                         None if p.get("image") is None else tuple(p["image"]))
            for p in data.get("pushes", [])
        )
        return cls(g, s, seg, pushes, timings_ms=dict(data.get("timing_ms", {})), suction_method=data.get("suction_method", "seal"))


def as_observation(x) -> Observation:
    """An :class:`Observation` from an Observation, a sensor ``Capture`` or a bare (N, 3) cloud."""
    if isinstance(x, Observation):
        return x
    if hasattr(x, "cloud") and hasattr(x, "T_world_camera"):
        return Observation.from_capture(x)
    arr = np.asarray(x, dtype=float)
    return Observation(points=arr)


class Scorer(ABC):
    """Proposes grasps, suctions, instances and pushes for an observation."""

    name: str = "scorer"

    @property
    def needs_object_ids(self) -> bool:
        """Whether :meth:`segment` reads the simulator's object id per point (``Observation.point_seg``,
        the oracle segmentation): captures for it must carry them."""
        return False

    @abstractmethod
    def segment(self, obs: Observation) -> Segmentation:
        """Instances of the observation (the executive counts and tracks objects with them)."""

    @abstractmethod
    def score(self, observation, reachable: Reachable | None = None, rng: np.random.Generator | None = None,
              segmentation: Segmentation | None = None) -> Proposals:
        """Proposals for ``observation`` (an :class:`Observation`, a ``Capture`` or an (N, 3) cloud).

        ``reachable(arm, T_world_tcp (N, 4, 4)) -> (N,) bool`` decides which instances need a push;
        without it no pushes are proposed. ``segmentation``: this observation's, when already computed.
        """


class AnalyticScorer(Scorer):
    """The model-free proposals of perception/ under the ``proposals:`` config section.

    Args:
        cfg: the whole config (tools per arm, cup radius, table and the ``proposals`` section).
        segmentation: ``depth_edges`` | ``euclidean`` | ``oracle``; default ``cfg.proposals.segmentation.method``.
            ``depth_edges`` needs the organized XYZ image, the camera and each point's pixel; an
            observation without them (a bare cloud) is segmented by ``euclidean``.
        suction_method: ``seal`` | ``normal_std``; default ``cfg.proposals.suction.method``.
    """

    name = "analytic"

    def __init__(self, cfg: PgsConfig, segmentation: str | None = None, suction_method: str | None = None):
        self.cfg = cfg
        self.pcfg = cfg.proposals
        self.segmentation_method = segmentation or self.pcfg.segmentation.method
        self.suction_method = suction_method or self.pcfg.suction.method
        if self.segmentation_method not in SEGMENTATION_METHODS:
            raise ValueError(f"segmentation {self.segmentation_method!r} is not valid (valid: {', '.join(SEGMENTATION_METHODS)})")
        if self.suction_method not in ("seal", "normal_std"):
            raise ValueError(f"suction method {self.suction_method!r} is not valid (valid: seal, normal_std)")
        self.tools = {"left": cfg.robot.tools.left, "right": cfg.robot.tools.right}
        self.gripper = gripper_geometry()
        self.suction = suction_geometry(cfg.robot.suction_cup_radius)
        from planning.collision_world import static_boxes

        # Points filling the drop-off bins' walls: the push tool's housing keeps clear of them.
        self.bin_wall_points = fixture_points([b for b in static_boxes(cfg) if "_wall" in b[0]])

    @property
    def needs_object_ids(self) -> bool:
        return self.segmentation_method == "oracle"

    def segment(self, obs: Observation) -> Segmentation:
        s = self.pcfg.segmentation
        if self.segmentation_method == "oracle":
            if obs.point_seg is None:
                raise ValueError("the oracle segmentation needs the simulator's ids per point (point_seg); this observation has none")
            return oracle_segmentation(obs.points, obs.point_seg, s.table_distance, s.table_fit_window)
        if self.segmentation_method == "depth_edges" and obs.xyz_image is not None and obs.has_camera and obs.cloud_pixel is not None:
            return depth_edge_segmentation(obs.points, obs.xyz_image, obs.T_world_camera, obs.K, obs.cloud_pixel, s)
        return euclidean_segmentation(obs.points, s.table_distance, s.table_fit_window, s.cluster_tolerance, s.min_cluster_points,
                                      obs.xyz_image if s.use_image else None, s.image_voxel, s.image_cluster_tolerance,
                                      s.side_merge_radius, s.concave_cut_deg, obs.viewpoint)

    def score(self, observation, reachable: Reachable | None = None, rng: np.random.Generator | None = None,
              segmentation: Segmentation | None = None) -> Proposals:
        obs = as_observation(observation)
        rng = rng if rng is not None else np.random.default_rng(0)
        pts = np.asarray(obs.points, dtype=float)
        times: dict[str, float] = {}
        t0 = time.perf_counter()
        seg = segmentation if segmentation is not None else self.segment(obs)
        times["segmentation"] = _ms(t0)
        t = time.perf_counter()
        tree = cKDTree(pts)
        if obs.normals is not None:
            normals = np.asarray(obs.normals, dtype=float)
        else:  # off the table by PCA; on it, the table plane's normal
            n = self.pcfg.normals
            normals = np.tile(seg.table_normal, (len(pts), 1))
            off = np.flatnonzero(seg.labels != TABLE)
            if len(off):
                normals[off] = estimate_normals(pts[off], n.k_neighbors, n.max_radius, obs.viewpoint, seg.labels[off]).normals
        times["normals"] = _ms(t)
        kinds = set(self.tools.values())
        t = time.perf_counter()
        grasps = GraspProposals.empty()
        if "gripper" in kinds:
            n = self.pcfg.normals
            grasps = propose_grasps(pts, normals, seg.labels, seg.table_normal, seg.table_offset, self.pcfg.grasp,
                                    self.gripper, rng, obs.viewpoint, seg.dense_points, seg.dense_labels,
                                    (n.k_neighbors, n.max_radius))
        times["grasp"] = _ms(t)
        t = time.perf_counter()
        suctions, point_suction = SuctionProposals.empty(), np.zeros(len(pts))
        if "suction" in kinds:
            scfg = dataclasses.replace(self.pcfg.suction, method=self.suction_method)
            suctions, point_suction = propose_suctions(pts, normals, seg.labels, scfg, self.suction, rng,
                                                       obs.xyz_image, obs.K, obs.T_world_camera, tree,
                                                       seg.dense_points, seg.dense_labels)
            suctions = within_lever(suctions, seg, self.pcfg.suction.max_lever)
        times["suction"] = _ms(t)
        times["total"] = _ms(t0)
        pushes = self.deferred_pushes(obs, seg, grasps, suctions, reachable, times)
        return Proposals(grasps, suctions, seg, pushes, point_suction, normals, times, self.suction_method)

    def deferred_pushes(self, obs: Observation, seg: Segmentation, grasps, suctions, reachable: Reachable | None,
                        times: dict[str, float]) -> Sequence[PushProposal]:
        """The pushes for these proposals under ``reachable`` (none without it), made when first read;
        their wall time then goes into ``times["push"]`` (and ``times["total"]``) [ms]."""
        if reachable is None:
            times["push"] = 0.0
            return ()

        def booked(dt_s: float) -> None:
            times["push"] = dt_s * 1000.0
            times["total"] = times.get("total", 0.0) + dt_s * 1000.0

        return DeferredPushes(lambda: self._pushes(obs, seg, grasps, suctions, reachable), booked)

    def pick_options(self, seg: Segmentation, grasps: GraspProposals, suctions: SuctionProposals,
                     reachable: Reachable) -> dict[int, list[tuple[str, np.ndarray]]]:
        """For each instance no arm can pick where it lies: [(arm, its tool's best proposals on it)]."""
        k = self.pcfg.push.top_k_reach
        out: dict[int, list[tuple[str, np.ndarray]]] = {}
        for inst in seg.instances:
            options, served = [], False
            for arm, kind in self.tools.items():
                props = grasps if kind == "gripper" else suctions
                sel = np.flatnonzero(props.instance == inst.id)
                sel = sel[np.argsort(-props.score[sel], kind="stable")][:k]
                if len(sel) == 0:
                    continue
                poses = props.T_world_tcp[sel]
                if np.any(reachable(arm, poses)):
                    served = True
                    break
                options.append((arm, poses))
            if not served and options:
                out[inst.id] = options
        return out

    def pushes_for(self, observation, proposals: Proposals, reachable: Reachable, instances=None) -> list[PushProposal]:
        """Push proposals for ``proposals`` of ``observation`` under another reach test (e.g. one that
        knows which proposals exact IK found out of reach), only for ``instances`` (ids) if given."""
        obs = as_observation(observation)
        return self._pushes(obs, proposals.segmentation, proposals.grasps, proposals.suctions, reachable, instances)

    def _pushes(self, obs: Observation, seg: Segmentation, grasps, suctions, reachable: Reachable,
                instances=None) -> list[PushProposal]:
        options = self.pick_options(seg, grasps, suctions, reachable)
        if instances is not None:
            options = {k: v for k, v in options.items() if k in set(instances)}
        if not options:
            return []
        tools = {arm: push_tool(kind, self.gripper, self.suction) for arm, kind in self.tools.items()}
        table = self.cfg.world.table
        project = obs.project if obs.has_camera else None
        return propose_pushes(obs.points, seg.labels, seg.table_height(obs.points), seg.instances, options, tools, reachable,
                              self.pcfg.push, table.x_range, table.y_range, seg.table_z,
                              project, self.bin_wall_points)


def within_lever(suctions: SuctionProposals, seg: Segmentation, max_lever: float) -> SuctionProposals:
    """The suctions within ``max_lever`` [m] (horizontally) of their instance's centroid: the cup holds
    the object's weight against its moment about the cup, and a far-off cup peels the object off
    (0: all of them). An object left without suctions is pushed, or taken by the other tool."""
    if max_lever <= 0.0 or len(suctions) == 0:
        return suctions
    centres = {inst.id: np.asarray(inst.centroid, float)[:2] for inst in seg.instances}
    c = np.array([centres.get(int(i), (np.inf, np.inf)) for i in suctions.instance], dtype=float)
    lever = np.linalg.norm(suctions.T_world_tcp[:, :2, 3] - c, axis=1)
    return suctions.take(np.flatnonzero(lever <= max_lever))


def _ms(t0: float) -> float:
    return (time.perf_counter() - t0) * 1000.0

