"""Typed, validated, immutable settings of a PGS run, loaded from YAML.

The shipped defaults are ``executive/defaults.yaml`` (see :data:`DEFAULT_CONFIG_PATH`); a user file
given with ``--config FILE`` overrides any subset of them. Every section is a frozen dataclass whose
fields carry their units; values are checked when the config is built, and a bad key or value raises
:class:`ConfigError` with one line naming the key and the valid choices.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, get_args, get_origin, get_type_hints

import yaml

DEFAULT_CONFIG_PATH = Path(__file__).with_name("defaults.yaml")


class ConfigError(ValueError):
    """A configuration file or value is malformed; the message is one line naming the key."""


def _check(ok: bool, key: str, message: str) -> None:
    if not ok:
        raise ConfigError(f"{key}: {message}")


# ------------------------------------------------------------------------------------------------
# Sections
# ------------------------------------------------------------------------------------------------
ToolKind = Literal["gripper", "suction"]
#: An arm backend name, validated against the registry in ``robot.backends.registry`` (which third
#: parties may extend), so it is a plain string here.
BackendName = str
IKSolverName = Literal["placo", "pinocchio"]
PlannerName = Literal["RRTConnect", "RRT", "RRTstar", "PRM", "KPIECE1", "BKPIECE1", "LBKPIECE1", "BITstar"]


@dataclass(frozen=True)
class ToolsConfig:
    """Which tool each arm carries."""

    left: ToolKind
    right: ToolKind


@dataclass(frozen=True)
class HomeConfig:
    """Home joint positions [rad] per arm, kinematic order 1, 2, 7, 3, 4, 5, 6."""

    left: tuple[float, ...]
    right: tuple[float, ...]

    def __post_init__(self):
        for arm in ("left", "right"):
            _check(len(getattr(self, arm)) == 7, arm, f"needs 7 joint values, got {len(getattr(self, arm))}")


@dataclass(frozen=True)
class RobotConfig:
    backend: BackendName
    tools: ToolsConfig
    suction_cup_radius: float  # [m]
    suction_hold_force: float  # [N] at a perfect seal
    gripper_force: float  # [N], at most ABB's 20 N
    home: HomeConfig

    def __post_init__(self):
        from robot.backends.registry import backend_names  # light: names only, no simulator import

        names = backend_names()
        _check(self.backend in names, "backend", f"{self.backend!r} is not valid (valid: {', '.join(names)})")
        _check(0.003 <= self.suction_cup_radius <= 0.03, "suction_cup_radius", f"must be in [0.003, 0.03] m, got {self.suction_cup_radius}")
        _check(0.0 < self.suction_hold_force <= 100.0, "suction_hold_force", f"must be in (0, 100] N, got {self.suction_hold_force}")
        _check(0.0 < self.gripper_force <= 20.0, "gripper_force", f"must be in (0, 20] N (ABB's maximum), got {self.gripper_force}")


#: [m] The robot's toe plate (robot/yumi/yumi.yaml) ends at x = 0.135 in front of the robot; the
#: clearing area starts 5 mm beyond it, whatever the table under the robot is.
CLEARING_NEAR_X = 0.14


@dataclass(frozen=True)
class TableConfig:
    """The clearing table: its top is z = 0 of the world.

    ``size`` and ``center`` are the table as given (INTERFACES.md); the robot stands on it. The
    clearing area (:attr:`x_range`, :attr:`y_range`) is the part in front of the robot's toe plate:
    a table whose near edge lies under the robot (x < :data:`CLEARING_NEAR_X`) is cleared from the
    toe plate on.
    """

    size: tuple[float, float]  # [m] extents along world x, y
    center: tuple[float, float]  # [m] centre in world x, y
    thickness: float  # [m]
    friction: float  # [-]

    def __post_init__(self):
        _check(len(self.size) == 2 and all(0.1 <= s <= 3.0 for s in self.size), "size", f"needs 2 extents in [0.1, 3.0] m, got {list(self.size)}")
        _check(len(self.center) == 2, "center", f"needs 2 values [x, y], got {list(self.center)}")
        far = self.center[0] + self.size[0] / 2
        _check(far >= CLEARING_NEAR_X + 0.1, "center",
               f"the table's far edge (x = {far:.3f} m) must lie at least 0.1 m beyond the robot's toe plate (x >= {CLEARING_NEAR_X + 0.1:.2f} m)")
        _check(0.005 <= self.thickness <= 0.2, "thickness", f"must be in [0.005, 0.2] m, got {self.thickness}")
        _check(0.05 <= self.friction <= 2.0, "friction", f"must be in [0.05, 2.0], got {self.friction}")

    @property
    def x_range(self) -> tuple[float, float]:
        """The clearing area along world x [m]: the table from the robot's toe plate on."""
        return (max(self.center[0] - self.size[0] / 2, CLEARING_NEAR_X), self.center[0] + self.size[0] / 2)

    @property
    def y_range(self) -> tuple[float, float]:
        return (self.center[1] - self.size[1] / 2, self.center[1] + self.size[1] / 2)


@dataclass(frozen=True)
class NoiseConfig:
    """PhoXi-like depth noise model (set ``enabled: false`` for ideal depth)."""

    enabled: bool
    depth_std: float  # [m] Gaussian depth noise
    edge_dropout: float  # [-] probability that a pixel on a depth edge is invalid
    edge_threshold: float  # [m] depth step that counts as an edge
    quantization: float  # [m] depth quantization step (0 = off)

    def __post_init__(self):
        _check(0.0 <= self.depth_std <= 0.01, "depth_std", f"must be in [0, 0.01] m, got {self.depth_std}")
        _check(0.0 <= self.edge_dropout <= 1.0, "edge_dropout", f"must be in [0, 1], got {self.edge_dropout}")
        _check(0.0 < self.edge_threshold <= 0.5, "edge_threshold", f"must be in (0, 0.5] m, got {self.edge_threshold}")
        _check(0.0 <= self.quantization <= 0.01, "quantization", f"must be in [0, 0.01] m, got {self.quantization}")


@dataclass(frozen=True)
class CameraConfig:
    """The overhead depth sensor, looking straight down; image x runs along world -y.

    ``position`` is the optical centre in world [m] (z = height above the table top);
    ``fovy_deg`` the vertical field of view [deg] (across the image's 772 rows natively).
    """

    position: tuple[float, float, float]
    resolution: tuple[int, int]  # [px] width, height
    fovy_deg: float
    near: float  # [m] nearest valid depth
    far: float  # [m] farthest valid depth
    noise: NoiseConfig

    def __post_init__(self):
        _check(len(self.position) == 3 and 0.5 <= self.position[2] <= 3.0, "position", f"needs [x, y, z] with z in [0.5, 3.0] m, got {list(self.position)}")
        _check(len(self.resolution) == 2 and all(32 <= r <= 4096 for r in self.resolution), "resolution", f"needs [width, height] in [32, 4096] px, got {list(self.resolution)}")
        _check(10.0 <= self.fovy_deg <= 120.0, "fovy_deg", f"must be in [10, 120] deg, got {self.fovy_deg}")
        _check(0.0 < self.near < self.far, "near", "must be positive and below far")


@dataclass(frozen=True)
class DropoffConfig:
    """Where each arm releases what it picked: a bin beside the table [m], outside the table area."""

    left: tuple[float, float]
    right: tuple[float, float]
    release_height: float  # [m] TCP height above the table top when releasing
    bin_size: tuple[float, float, float]  # [m] inner extents x, y and wall height

    def __post_init__(self):
        _check(0.05 <= self.release_height <= 0.6, "release_height", f"must be in [0.05, 0.6] m, got {self.release_height}")


@dataclass(frozen=True)
class WorldConfig:
    table: TableConfig
    camera: CameraConfig
    dropoff: DropoffConfig


@dataclass(frozen=True)
class SimConfig:
    """MuJoCo settings."""

    timestep: float  # [s]
    control_rate_hz: float  # [Hz] rate of trajectory samples sent to the servos

    def __post_init__(self):
        _check(1e-4 <= self.timestep <= 0.01, "timestep", f"must be in [1e-4, 0.01] s, got {self.timestep}")
        _check(10.0 <= self.control_rate_hz <= 2000.0, "control_rate_hz", f"must be in [10, 2000] Hz, got {self.control_rate_hz}")


RetimerName = Literal["toppra", "ruckig"]


@dataclass(frozen=True)
class IKConfig:
    """Inverse kinematics per arm (``planning.ik``)."""

    solver: IKSolverName
    time_budget_ms: float  # [ms] per pose, all starts and tool alternatives together
    tol_position: float  # [m]
    tol_rotation: float  # [rad]
    max_iterations: int  # [-] iterations per start
    damping: float  # [-] Levenberg-Marquardt damping added to J^T J (pinocchio)
    max_step: float  # [rad] largest joint step per iteration
    library_seeds: int  # [-] nearest seed-library configurations tried after the caller's seed
    self_collision_margin: float  # [m] placo: distance kept between links by its self-collision constraint
    min_conditioning: float  # [-] smallest TCP Jacobian singular value preferred (lower: near a singularity, kept only as a fallback)
    min_limit_margin: float  # [rad] distance to every joint limit preferred (closer: kept only as a fallback)
    max_starts: int = 0  # [-] starts per pose (0: as many as the time budget allows); a cap makes results independent of machine load

    def __post_init__(self):
        _check(0 <= self.max_starts <= 10000, "max_starts", f"must be in [0, 10000] (0: no cap), got {self.max_starts}")
        _check(0.1 <= self.time_budget_ms <= 10000.0, "time_budget_ms", f"must be in [0.1, 10000] ms, got {self.time_budget_ms}")
        _check(0.0 < self.tol_position <= 0.01, "tol_position", f"must be in (0, 0.01] m, got {self.tol_position}")
        _check(0.0 < self.tol_rotation <= 0.1, "tol_rotation", f"must be in (0, 0.1] rad, got {self.tol_rotation}")
        _check(1 <= self.max_iterations <= 10000, "max_iterations", f"must be in [1, 10000], got {self.max_iterations}")
        _check(0.0 < self.damping <= 1.0, "damping", f"must be in (0, 1], got {self.damping}")
        _check(0.01 <= self.max_step <= 2.0, "max_step", f"must be in [0.01, 2] rad, got {self.max_step}")
        _check(0 <= self.library_seeds <= 64, "library_seeds", f"must be in [0, 64], got {self.library_seeds}")
        _check(0.0 <= self.self_collision_margin <= 0.05, "self_collision_margin", f"must be in [0, 0.05] m, got {self.self_collision_margin}")
        _check(0.0 <= self.min_conditioning <= 0.2, "min_conditioning", f"must be in [0, 0.2], got {self.min_conditioning}")
        _check(0.0 <= self.min_limit_margin <= 0.5, "min_limit_margin", f"must be in [0, 0.5] rad, got {self.min_limit_margin}")


@dataclass(frozen=True)
class PlannerConfig:
    """OMPL joint-space planning of one arm (``planning.planner``)."""

    name: PlannerName
    max_iterations: int  # [-] planner iterations for finding a path: the budget that decides, the same under any load
    time_budget_s: float  # [s] wall-time ceiling for finding a path (a safety net: binds only far below the iterations' pace)
    simplify_rounds: int  # [-] shortcut rounds for shortening it (fewer when a round changes nothing)
    simplify_time_s: float  # [s] wall-time ceiling for shortening it (a safety net, as time_budget_s)
    resolution: float  # [rad] motion-validation step in joint space (max-norm)
    range: float  # [rad] planner extension length (0: OMPL's default)
    direct_first: bool  # try the straight joint-space segment before calling OMPL

    def __post_init__(self):
        _check(1 <= self.max_iterations <= 10_000_000, "max_iterations", f"must be in [1, 1e7], got {self.max_iterations}")
        _check(0.001 <= self.time_budget_s <= 600.0, "time_budget_s", f"must be in [0.001, 600] s, got {self.time_budget_s}")
        _check(0 <= self.simplify_rounds <= 1000, "simplify_rounds", f"must be in [0, 1000], got {self.simplify_rounds}")
        _check(0.0 <= self.simplify_time_s <= 60.0, "simplify_time_s", f"must be in [0, 60] s, got {self.simplify_time_s}")
        _check(0.001 <= self.resolution <= 0.2, "resolution", f"must be in [0.001, 0.2] rad, got {self.resolution}")
        _check(0.0 <= self.range <= 10.0, "range", f"must be in [0, 10] rad, got {self.range}")


@dataclass(frozen=True)
class CollisionConfig:
    """The perceived collision world (``planning.collision``)."""

    octree_resolution: float  # [m] leaf size of the scene octree built from the point cloud
    table_clearance: float  # [m] cloud points below this height belong to the table box, not the octree
    padding: float  # [m] security margin between the robot and the bins and scene
    table_padding: float  # [m] security margin between the robot and the table top
    robot_filter_margin: float  # [m] cloud points this close to the robot's own shapes are dropped
    allow_radius: float  # [m] horizontal radius around the target left out for the tool near the end of an approach
    allow_distance: float  # [m] last part of an approach during which that neighbourhood is allowed
    sample_pairs: int  # [-] random configurations per arm used to find never-colliding link pairs (0: keep all)

    def __post_init__(self):
        _check(0.002 <= self.octree_resolution <= 0.05, "octree_resolution", f"must be in [0.002, 0.05] m, got {self.octree_resolution}")
        _check(0.0 <= self.table_clearance <= 0.03, "table_clearance", f"must be in [0, 0.03] m, got {self.table_clearance}")
        _check(0.0 <= self.padding <= 0.05, "padding", f"must be in [0, 0.05] m, got {self.padding}")
        _check(0.0 <= self.table_padding <= 0.05, "table_padding", f"must be in [0, 0.05] m, got {self.table_padding}")
        _check(0.0 <= self.robot_filter_margin <= 0.05, "robot_filter_margin", f"must be in [0, 0.05] m, got {self.robot_filter_margin}")
        _check(0.0 <= self.allow_radius <= 0.2, "allow_radius", f"must be in [0, 0.2] m, got {self.allow_radius}")
        _check(0.0 <= self.allow_distance <= 0.2, "allow_distance", f"must be in [0, 0.2] m, got {self.allow_distance}")
        _check(0 <= self.sample_pairs <= 1_000_000, "sample_pairs", f"must be in [0, 1000000], got {self.sample_pairs}")


@dataclass(frozen=True)
class ReachabilityConfig:
    """The seed library and the precomputed reachability map over the table (``planning.reachability``).

    The map covers the table grown by ``margin`` at ``step`` in x and y, the TCP heights ``z_levels``,
    approach directions tilted ``tilts_deg`` from straight down at ``azimuths`` azimuths each, and
    (gripper only) ``yaw_bins`` tool yaws over 180 deg.
    """

    library_size: int  # [-] random valid configurations per arm (IK seeds and map seeds)
    step: float  # [m] grid step in x and y
    margin: float  # [m] how far the map reaches beyond the table edges
    z_levels: tuple[float, ...]  # [m] TCP heights above the table top
    tilts_deg: tuple[float, ...]  # [deg] approach tilts from straight down
    azimuths: int  # [-] azimuths per non-zero tilt
    yaw_bins: int  # [-] gripper yaw bins over [0, 180) deg
    iterations: int  # [-] batched IK iterations per seed round when building the map
    seed_rounds: int  # [-] seed rounds (nearest library samples) per cell

    def __post_init__(self):
        _check(100 <= self.library_size <= 1_000_000, "library_size", f"must be in [100, 1000000], got {self.library_size}")
        _check(0.005 <= self.step <= 0.2, "step", f"must be in [0.005, 0.2] m, got {self.step}")
        _check(0.0 <= self.margin <= 0.3, "margin", f"must be in [0, 0.3] m, got {self.margin}")
        _check(len(self.z_levels) >= 1 and all(-0.05 <= z <= 0.6 for z in self.z_levels), "z_levels", f"needs heights in [-0.05, 0.6] m, got {list(self.z_levels)}")
        _check(len(self.tilts_deg) >= 1 and all(0.0 <= t <= 90.0 for t in self.tilts_deg), "tilts_deg", f"needs tilts in [0, 90] deg, got {list(self.tilts_deg)}")
        _check(1 <= self.azimuths <= 64, "azimuths", f"must be in [1, 64], got {self.azimuths}")
        _check(1 <= self.yaw_bins <= 36, "yaw_bins", f"must be in [1, 36], got {self.yaw_bins}")
        _check(1 <= self.iterations <= 500, "iterations", f"must be in [1, 500], got {self.iterations}")
        _check(1 <= self.seed_rounds <= 16, "seed_rounds", f"must be in [1, 16], got {self.seed_rounds}")


@dataclass(frozen=True)
class CartesianConfig:
    """Straight tool lines: approach, lift and push strokes (``planning.cartesian``)."""

    step: float  # [m] IK waypoint spacing along a line
    max_joint_step: float  # [rad] largest joint change between consecutive waypoints (continuity check)
    approach_distance: float  # [m] default pre-pose offset back along the tool z for picks
    lift_distance: float  # [m] default lift after a pick

    def __post_init__(self):
        _check(0.001 <= self.step <= 0.05, "step", f"must be in [0.001, 0.05] m, got {self.step}")
        _check(0.01 <= self.max_joint_step <= 1.0, "max_joint_step", f"must be in [0.01, 1] rad, got {self.max_joint_step}")
        _check(0.0 <= self.approach_distance <= 0.3, "approach_distance", f"must be in [0, 0.3] m, got {self.approach_distance}")
        _check(0.0 <= self.lift_distance <= 0.5, "lift_distance", f"must be in [0, 0.5] m, got {self.lift_distance}")


@dataclass(frozen=True)
class TimingConfig:
    """Time parameterization (``planning.timing``)."""

    retimer: RetimerName  # toppra: time-optimal along the path; ruckig: jerk-limited through waypoints at rest
    gridpoints: int  # [-] TOPPRA grid points per path (at least)
    limit_margin: float  # [-] fraction of each limit TOPPRA plans with (the sampled result is checked against 1.0)
    max_deviation: float  # [rad] largest deviation of the smoothed path from the planned polyline

    def __post_init__(self):
        _check(10 <= self.gridpoints <= 5000, "gridpoints", f"must be in [10, 5000], got {self.gridpoints}")
        _check(0.5 <= self.limit_margin <= 1.0, "limit_margin", f"must be in [0.5, 1.0], got {self.limit_margin}")
        _check(0.0001 <= self.max_deviation <= 0.2, "max_deviation", f"must be in [0.0001, 0.2] rad, got {self.max_deviation}")


@dataclass(frozen=True)
class LimitsConfig:
    """Fractions of the YuMi's joint limits that trajectories may use, and the check's tolerance."""

    velocity_scale: float
    acceleration_scale: float
    jerk_scale: float
    tolerance: float  # [-] relative slack of the final limit check on sampled trajectories

    def __post_init__(self):
        for name in ("velocity_scale", "acceleration_scale", "jerk_scale"):
            v = getattr(self, name)
            _check(0.01 <= v <= 1.0, name, f"must be in [0.01, 1.0], got {v}")
        _check(0.0 <= self.tolerance <= 0.1, "tolerance", f"must be in [0, 0.1], got {self.tolerance}")


@dataclass(frozen=True)
class PlanningConfig:
    ik: IKConfig
    planner: PlannerConfig
    collision: CollisionConfig
    reachability: ReachabilityConfig
    cartesian: CartesianConfig
    timing: TimingConfig


# --- network ---
FpsMethod = Literal["bucket_kdline", "bucket_kdtree", "npdu_kdtree", "vanilla"]
KernelName = Literal["gaussian", "flat"]
DeviceName = Literal["cpu", "cuda"]


@dataclass(frozen=True)
class BinsConfig:
    """Bin classification + residual regression of the PGS prehensile parameters (the paper, Sec. III-A).

    Grasp centre offsets x, y, z [m] from the interest point are binned over [-center_range_m,
    center_range_m]; the width [m] over ``width_range_m``; azimuth theta1 over [0, 2 pi), elevation
    theta2 over [0, pi/2], in-plane rotation theta3 over [-pi, pi) [rad]. ``grasp_symmetric``: a
    parallel-jaw grasp equals itself turned by pi about its approach axis, so grasp targets are folded
    to theta3 in [-pi/2, pi/2) (bins still span the paper's [-pi, pi)).
    """

    center_range_m: float  # [m] half range of the grasp-centre offset bins, per axis
    center_bins: int
    width_range_m: tuple[float, float]  # [m] grasp opening width range
    width_bins: int
    theta1_bins: int  # azimuth, over [0, 2 pi)
    theta2_bins: int  # elevation, over [0, pi/2]
    theta3_bins: int  # in-plane rotation, over [-pi, pi)
    grasp_symmetric: bool

    def __post_init__(self):
        _check(0.005 <= self.center_range_m <= 0.2, "center_range_m", f"must be in [0.005, 0.2] m, got {self.center_range_m}")
        _check(len(self.width_range_m) == 2 and 0.0 <= self.width_range_m[0] < self.width_range_m[1] <= 0.3,
               "width_range_m", f"needs [min, max] with 0 <= min < max <= 0.3 m, got {list(self.width_range_m)}")
        for name in ("center_bins", "width_bins", "theta1_bins", "theta2_bins", "theta3_bins"):
            v = getattr(self, name)
            _check(1 <= v <= 72, name, f"must be in [1, 72], got {v}")


@dataclass(frozen=True)
class PrehensileNetConfig:
    """PointNet++ (multi-scale grouping) backbone with a grasp head and a suction head.

    Level l of ``sa_*`` samples ``sa_npoints[l]`` centroids by farthest point sampling and groups, per
    scale s, at most ``sa_nsamples[l][s]`` neighbours within ``sa_radii_m[l][s]`` [m] through the
    shared MLP ``sa_mlps[l][s]``; ``fp_mlps[l]`` is the feature-propagation MLP back to level l.
    """

    num_points: int  # input cloud size
    sa_npoints: tuple[int, ...]
    sa_radii_m: tuple[tuple[float, ...], ...]  # [m]
    sa_nsamples: tuple[tuple[int, ...], ...]
    sa_mlps: tuple[tuple[tuple[int, ...], ...], ...]
    fp_mlps: tuple[tuple[int, ...], ...]
    head_channels: int  # hidden width of each head
    height_scale_m: float  # [m] the input feature is the point height z / height_scale_m
    fps: FpsMethod
    fps_kdline_height: int  # tree height of fpsample's bucket_kdline variant

    def __post_init__(self):
        n = len(self.sa_npoints)
        _check(n >= 1, "sa_npoints", "needs at least one set-abstraction level")
        _check(64 <= self.num_points <= 200000, "num_points", f"must be in [64, 200000], got {self.num_points}")
        prev = self.num_points
        for i, m in enumerate(self.sa_npoints):
            _check(1 <= m <= prev, "sa_npoints", f"level {i} samples {m} of {prev} points; each level needs 1..previous level's count")
            prev = m
        for name in ("sa_radii_m", "sa_nsamples", "sa_mlps"):
            _check(len(getattr(self, name)) == n, name, f"needs one entry per level ({n}), got {len(getattr(self, name))}")
        for i in range(n):
            k = len(self.sa_radii_m[i])
            _check(k >= 1 and len(self.sa_nsamples[i]) == k and len(self.sa_mlps[i]) == k, "sa_radii_m",
                   f"level {i}: radii, nsamples and mlps need the same number of scales (>= 1)")
            _check(all(0.0 < r <= 2.0 for r in self.sa_radii_m[i]), "sa_radii_m", f"level {i}: radii must be in (0, 2] m")
            _check(all(1 <= s <= 256 for s in self.sa_nsamples[i]), "sa_nsamples", f"level {i}: nsamples must be in [1, 256]")
            _check(all(len(m) >= 1 and all(c >= 1 for c in m) for m in self.sa_mlps[i]), "sa_mlps", f"level {i}: each MLP needs >= 1 positive width")
        _check(len(self.fp_mlps) == n and all(len(m) >= 1 and all(c >= 1 for c in m) for m in self.fp_mlps), "fp_mlps",
               f"needs {n} MLPs (one per level) of positive widths")
        _check(1 <= self.head_channels <= 1024, "head_channels", f"must be in [1, 1024], got {self.head_channels}")
        _check(0.001 <= self.height_scale_m <= 10.0, "height_scale_m", f"must be in [0.001, 10] m, got {self.height_scale_m}")
        _check(1 <= self.fps_kdline_height <= 16, "fps_kdline_height", f"must be in [1, 16], got {self.fps_kdline_height}")


@dataclass(frozen=True)
class SegmentationNetConfig:
    """The improved U-Net on the organized XYZ image (GroupNorm + ReLU, dilations, ESP modules).

    The H x W x 3 world XYZ image is subsampled by ``input_stride`` (every stride-th pixel, so depth
    edges are not blurred) and zero-padded to a multiple of 16; x and y are centred on the mean of the
    valid pixels, and all three are divided by ``xyz_scale_m``.
    """

    input_stride: int
    channels: tuple[int, int, int, int, int]  # per U-Net level, the last is the bottleneck
    groups: int  # GroupNorm groups (divides every channel count)
    esp_branches: int  # parallel dilated branches in an ESP module (dilations 1, 2, 4, ...)
    bottleneck_dilation: int  # dilation of the 9th (bottleneck) convolution
    num_classes: int  # 3: background, table, object (UOIS); 2: background, object
    xyz_scale_m: float  # [m]

    def __post_init__(self):
        _check(1 <= self.input_stride <= 16, "input_stride", f"must be in [1, 16], got {self.input_stride}")
        _check(all(c >= 1 for c in self.channels), "channels", "must be positive")
        _check(self.groups >= 1 and all(c % self.groups == 0 for c in self.channels), "groups",
               f"must divide every channel count {list(self.channels)}, got {self.groups}")
        _check(2 <= self.esp_branches <= 6, "esp_branches", f"must be in [2, 6], got {self.esp_branches}")
        _check(all(c % self.esp_branches == 0 for c in self.channels[2:]), "esp_branches",
               f"must divide the channels of the ESP levels 3..5 {list(self.channels[2:])}, got {self.esp_branches}")
        _check(1 <= self.bottleneck_dilation <= 8, "bottleneck_dilation", f"must be in [1, 8], got {self.bottleneck_dilation}")
        _check(self.num_classes in (2, 3), "num_classes", f"must be 2 (background, object) or 3 (background, table, object), got {self.num_classes}")
        _check(0.01 <= self.xyz_scale_m <= 10.0, "xyz_scale_m", f"must be in [0.01, 10] m, got {self.xyz_scale_m}")


@dataclass(frozen=True)
class MeanShiftConfig:
    """Mean-shift clustering of the predicted object centres (xyz + offset) into instances."""

    bandwidth_m: float  # [m] kernel bandwidth
    kernel: KernelName
    max_iters: int
    num_seeds: int  # seeds drawn by farthest point sampling of the votes
    min_instance_pixels: int  # instances smaller than this (at the network's resolution) are dropped

    def __post_init__(self):
        _check(0.001 <= self.bandwidth_m <= 0.5, "bandwidth_m", f"must be in [0.001, 0.5] m, got {self.bandwidth_m}")
        _check(1 <= self.max_iters <= 200, "max_iters", f"must be in [1, 200], got {self.max_iters}")
        _check(1 <= self.num_seeds <= 10000, "num_seeds", f"must be in [1, 10000], got {self.num_seeds}")
        _check(0 <= self.min_instance_pixels <= 100000, "min_instance_pixels", f"must be in [0, 100000], got {self.min_instance_pixels}")


@dataclass(frozen=True)
class NetworkLossConfig:
    """Loss weights: loss_pre = grasp (focal + bins + score) + suction (same); loss_nonpre = lambda_fg l_fg + lambda_co l_co."""

    focal_alpha: float
    focal_gamma: float
    grasp_focal: float
    grasp_bins: float
    grasp_score: float
    suction_focal: float
    suction_bins: float
    suction_score: float
    lambda_fg: float
    lambda_co: float
    huber_delta_m: float  # [m] where the centre-offset Huber loss turns from quadratic to linear

    def __post_init__(self):
        _check(0.0 <= self.focal_alpha <= 1.0, "focal_alpha", f"must be in [0, 1], got {self.focal_alpha}")
        _check(0.0 <= self.focal_gamma <= 10.0, "focal_gamma", f"must be in [0, 10], got {self.focal_gamma}")
        for name in ("grasp_focal", "grasp_bins", "grasp_score", "suction_focal", "suction_bins", "suction_score", "lambda_fg", "lambda_co"):
            v = getattr(self, name)
            _check(0.0 <= v <= 1000.0, name, f"must be in [0, 1000], got {v}")
        _check(1e-5 <= self.huber_delta_m <= 1.0, "huber_delta_m", f"must be in [1e-5, 1] m, got {self.huber_delta_m}")


@dataclass(frozen=True)
class TrainConfig:
    """Adam + divide-on-plateau schedule, as the paper (batch 8); ``iterations`` optimizer steps in all."""

    lr: float
    lr_decay: float  # factor applied when the validation loss plateaus
    plateau_patience: int  # [epochs] without improvement before the decay
    min_lr: float
    weight_decay: float
    batch_size: int
    iterations: int
    val_fraction: float  # share of the scenes held out for validation (split by file name hash)
    checkpoint_every: int  # [iterations]
    num_workers: int  # DataLoader worker processes (0: in the main process)
    augment: bool  # random rotation about the vertical axis and 1 mm jitter (prehensile only)

    def __post_init__(self):
        _check(1e-7 <= self.lr <= 1.0, "lr", f"must be in [1e-7, 1], got {self.lr}")
        _check(0.0 < self.lr_decay <= 1.0, "lr_decay", f"must be in (0, 1], got {self.lr_decay}")
        _check(0 <= self.plateau_patience <= 1000, "plateau_patience", f"must be in [0, 1000], got {self.plateau_patience}")
        _check(0.0 <= self.min_lr <= self.lr, "min_lr", f"must be in [0, lr], got {self.min_lr}")
        _check(0.0 <= self.weight_decay <= 1.0, "weight_decay", f"must be in [0, 1], got {self.weight_decay}")
        _check(1 <= self.batch_size <= 1024, "batch_size", f"must be in [1, 1024], got {self.batch_size}")
        _check(1 <= self.iterations <= 10_000_000, "iterations", f"must be in [1, 1e7], got {self.iterations}")
        _check(0.0 <= self.val_fraction < 1.0, "val_fraction", f"must be in [0, 1), got {self.val_fraction}")
        _check(1 <= self.checkpoint_every, "checkpoint_every", f"must be >= 1, got {self.checkpoint_every}")
        _check(0 <= self.num_workers <= 64, "num_workers", f"must be in [0, 64], got {self.num_workers}")


@dataclass(frozen=True)
class InferenceConfig:
    """Turning network outputs into proposals."""

    grasp_threshold: float  # positivity probability a point needs to propose a grasp
    suction_threshold: float
    max_grasps: int
    max_suctions: int
    nms_distance_m: float  # [m] proposals closer than this to a better one are dropped
    nms_angle_rad: float  # [rad] ... when their approach axes are also within this angle
    num_threads: int  # torch CPU threads (0: leave torch's default)
    #: the executive's grasps (LearnedScorer.score) are tested against the observed cloud and the
    #: table as the analytic ones are (fingers, housing, approach sweep): GraspNet's model-free
    #: collision detector; the raw network output (``predict``) is not
    collision_check: bool = True
    collision_pool: int = 3  # with the check, NMS keeps this x max_grasps and the first max_grasps free ones stay
    #: the executive's learned suctions must also pass the analytic seal test on the observed image
    #: (a complete, flat ring of their instance under the cup: the ``proposals.suction`` rules); the
    #: network still ranks them
    seal_check: bool = True

    def __post_init__(self):
        for name in ("grasp_threshold", "suction_threshold"):
            v = getattr(self, name)
            _check(0.0 <= v <= 1.0, name, f"must be in [0, 1], got {v}")
        for name in ("max_grasps", "max_suctions"):
            v = getattr(self, name)
            _check(1 <= v <= 100000, name, f"must be in [1, 100000], got {v}")
        _check(0.0 <= self.nms_distance_m <= 0.5, "nms_distance_m", f"must be in [0, 0.5] m, got {self.nms_distance_m}")
        _check(0.0 <= self.nms_angle_rad <= 3.1416, "nms_angle_rad", f"must be in [0, pi] rad, got {self.nms_angle_rad}")
        _check(0 <= self.num_threads <= 256, "num_threads", f"must be in [0, 256], got {self.num_threads}")
        _check(isinstance(self.collision_check, bool), "collision_check", f"must be true or false, got {self.collision_check!r}")
        _check(1 <= self.collision_pool <= 20, "collision_pool", f"must be in [1, 20], got {self.collision_pool}")
        _check(isinstance(self.seal_check, bool), "seal_check", f"must be true or false, got {self.seal_check!r}")


@dataclass(frozen=True)
class DatasetConfig:
    """``pgs dataset``: random settled library scenes, noisy sensor captures, dense labels from the meshes.

    Each scene draws its object count uniformly from ``objects`` [min, max]; a scene is in the test
    split when a hash of its seed falls in the ``test_fraction`` share (stable as scenes are added).
    """

    objects: tuple[int, int]  # [min, max] objects per scene
    test_fraction: float  # share of the scenes held out for ``pgs eval``
    noise: bool  # the sensor's noise model on the captures (world.camera.noise)
    suction_wrench: bool  # suction target scores = seal x wrench score (SuctionNet's quality), else the seal score

    def __post_init__(self):
        _check(len(self.objects) == 2 and 1 <= self.objects[0] <= self.objects[1] <= 60, "objects",
               f"needs [min, max] with 1 <= min <= max <= 60, got {list(self.objects)}")
        _check(0.0 < self.test_fraction < 1.0, "test_fraction", f"must be in (0, 1), got {self.test_fraction}")


@dataclass(frozen=True)
class EvalConfig:
    """``pgs eval``: how predicted grasps and suctions are checked against the scene meshes.

    A grasp's contacts are the extreme surface samples (``sample_spacing_m`` apart) along the closing
    axis inside the pads' closing region, their normals the mean of the samples within
    ``contact_band_m`` of each extreme; its minimum friction is tan of the larger angle between the
    closing axis and the inward contact normals (inf when it collides, grasps nothing or two objects).
    A suction's quality is the seal score on the mesh samples times a wrench score
    ``max(0, 1 - m g d / (F_hold r_cup))`` (``d`` [m]: the centre of mass's distance from the cup axis).
    """

    sample_spacing_m: float  # [m] surface samples of the meshes for the checks
    contact_band_m: float  # [m]
    wrench: bool  # multiply the suction quality by the wrench score (SuctionNet's seal x wrench)
    top_k: int  # predictions per scene the AP counts (GraspNet / SuctionNet: 50)

    def __post_init__(self):
        _check(0.0005 <= self.sample_spacing_m <= 0.01, "sample_spacing_m", f"must be in [0.0005, 0.01] m, got {self.sample_spacing_m}")
        _check(0.0 < self.contact_band_m <= 0.01, "contact_band_m", f"must be in (0, 0.01] m, got {self.contact_band_m}")
        _check(1 <= self.top_k <= 1000, "top_k", f"must be in [1, 1000], got {self.top_k}")


@dataclass(frozen=True)
class NetworkConfig:
    """The learned PGS scorer: sizes, bin coding, losses, training and inference settings, and the
    data set builder's and evaluation's settings."""

    bins: BinsConfig
    prehensile: PrehensileNetConfig
    segmentation: SegmentationNetConfig
    meanshift: MeanShiftConfig
    loss: NetworkLossConfig
    train_prehensile: TrainConfig
    train_segmentation: TrainConfig
    inference: InferenceConfig
    device: DeviceName  # where training and inference run
    dataset: DatasetConfig
    eval: EvalConfig
# --- end network ---


@dataclass(frozen=True)
class PgsConfig:
    """All settings of a run."""

    robot: RobotConfig
    world: WorldConfig
    sim: SimConfig
    planning: PlanningConfig
    limits: LimitsConfig
    control: ControlConfig
    # --- scene ---
    scene: SceneConfig
    sensor: SensorConfig
    # --- end scene ---
    proposals: ProposalsConfig  # --- proposals ---
    mission: "MissionConfig"  # --- mission ---
    # --- network ---
    network: NetworkConfig


# ------------------------------------------------------------------------------------------------
# Building from plain data
# ------------------------------------------------------------------------------------------------
def _type_name(tp) -> str:
    if get_origin(tp) is Literal:
        return "one of " + ", ".join(map(str, get_args(tp)))
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is bool:
        return "true or false"
    if tp is str:
        return "a string"
    return getattr(tp, "__name__", str(tp))


def _convert(value: Any, tp, key: str):
    origin = get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{key}: expected a mapping of {', '.join(f.name for f in dataclasses.fields(tp))}, got {value!r}")
        return build(tp, value, key)
    if origin is Literal:
        choices = get_args(tp)
        if value not in choices:
            raise ConfigError(f"{key}: {value!r} is not valid (valid: {', '.join(map(str, choices))})")
        return value
    if origin in (typing.Union, types.UnionType):
        args = [a for a in get_args(tp) if a is not type(None)]
        return None if value is None else _convert(value, args[0], key)
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{key}: expected {len(args)} values, got {len(value)}")
        return tuple(_convert(v, a, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    raise TypeError(f"unsupported config type {tp!r} at {key}")  # a bug in a section definition


def build(cls, data: dict, prefix: str = ""):
    """Build the dataclass ``cls`` from a mapping holding every field."""
    hints = get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    for key in data:
        if key not in names:
            where = f"{prefix}.{key}" if prefix else str(key)
            raise ConfigError(f"{where}: unknown key (valid: {', '.join(names)})")
    for name in names:
        if name not in data:
            where = f"{prefix}.{name}" if prefix else name
            raise ConfigError(f"{where}: missing key")
    kwargs = {k: _convert(v, hints[k], f"{prefix}.{k}" if prefix else k) for k, v in data.items()}
    try:
        return cls(**kwargs)
    except ConfigError as e:
        raise ConfigError(f"{prefix}.{e}" if prefix else str(e)) from None


def to_dict(obj) -> Any:
    """A config as plain data (lists for tuples), e.g. for ``pgs config show``."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple):
        return [to_dict(v) for v in obj]
    return obj


def _merge(base: dict, override: dict) -> dict:
    out = dict(base)
    for k, v in override.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _read_yaml(path: Path) -> dict:
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise ConfigError(f"{path}: cannot read config file ({e.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{path}: not valid YAML{where}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of sections (valid: {', '.join(f.name for f in dataclasses.fields(PgsConfig))})")
    return data


def load_config(path: str | Path | None = None, overrides: dict | None = None) -> PgsConfig:
    """The shipped defaults, overridden by the file at ``path`` and then by ``overrides``."""
    data = _read_yaml(DEFAULT_CONFIG_PATH)
    if path is not None:
        data = _merge(data, _read_yaml(Path(path)))
    if overrides:
        data = _merge(data, overrides)
    return build(PgsConfig, data)


def dump_config(cfg: PgsConfig) -> str:
    return yaml.safe_dump(to_dict(cfg), sort_keys=False, default_flow_style=None, width=110)


# --- backend ---
@dataclass(frozen=True)
class ServoConfig:
    """The simulated arm controller (MuJoCo backend): joint position servos plus a model-based torque
    feed-forward (the inverse dynamics of the reference), as an industrial controller has.

    Gains per joint for the big axes (ABB 1, 2, 7, 3) and the wrist axes (4, 5, 6). ``armature`` is the
    reflected rotor inertia [kg m^2] that keeps the stiff servos stable; ``damping`` the joint
    friction [N m s/rad].
    """

    kp_big_nm_per_rad: float
    kv_big_nms_per_rad: float
    kp_wrist_nm_per_rad: float
    kv_wrist_nms_per_rad: float
    armature_big_kgm2: float
    armature_wrist_kgm2: float
    damping_nms_per_rad: float
    feedforward: bool  # add the reference's inverse-dynamics torque and the servo's velocity term

    def __post_init__(self):
        for name in ("kp_big_nm_per_rad", "kp_wrist_nm_per_rad"):
            v = getattr(self, name)
            _check(1.0 <= v <= 1e5, name, f"must be in [1, 1e5] N m/rad, got {v}")
        for name in ("kv_big_nms_per_rad", "kv_wrist_nms_per_rad"):
            v = getattr(self, name)
            _check(0.0 <= v <= 1e4, name, f"must be in [0, 1e4] N m s/rad, got {v}")
        for name in ("armature_big_kgm2", "armature_wrist_kgm2"):
            v = getattr(self, name)
            _check(0.0 <= v <= 10.0, name, f"must be in [0, 10] kg m^2, got {v}")
        _check(0.0 <= self.damping_nms_per_rad <= 100.0, "damping_nms_per_rad",
               f"must be in [0, 100] N m s/rad, got {self.damping_nms_per_rad}")


@dataclass(frozen=True)
class TrackingConfig:
    """When a motion may start, counts as done, or is stopped (both backends).

    A trajectory must start within ``start_tolerance_rad`` of the arm's joint positions. After its last
    sample the motion is done once every joint is within ``settle_tolerance_rad`` of the goal and
    slower than ``settle_speed_rad_s``; if that takes longer than ``settle_timeout_s`` it fails
    (blocked). A joint error above ``collision_error_rad`` at any time stops the arm (ABB's motion
    supervision: something is in the way); a stopped arm backs off along its path by ``backoff_s``
    of the path's time, so nothing stays pressed. While the tool holds an object (the sensors: fingers
    held apart, or a seal) that error is ``holding_tune`` x ``collision_error_rad``: the held load is
    not in the servos' feed-forward, so the wrist lags more (as ABB's supervision is tuned up, or told
    the load, for a gripped piece).
    """

    start_tolerance_rad: float
    settle_tolerance_rad: float
    settle_speed_rad_s: float
    settle_timeout_s: float
    collision_error_rad: float
    backoff_s: float
    holding_tune: float  # [-] collision_error_rad x this while the tool holds an object (its load is not in the servos' feed-forward)

    def __post_init__(self):
        _check(0.0 < self.start_tolerance_rad <= 0.5, "start_tolerance_rad", f"must be in (0, 0.5] rad, got {self.start_tolerance_rad}")
        _check(0.0 < self.settle_tolerance_rad <= 0.1, "settle_tolerance_rad", f"must be in (0, 0.1] rad, got {self.settle_tolerance_rad}")
        _check(0.0 < self.settle_speed_rad_s <= 1.0, "settle_speed_rad_s", f"must be in (0, 1] rad/s, got {self.settle_speed_rad_s}")
        _check(0.0 < self.settle_timeout_s <= 10.0, "settle_timeout_s", f"must be in (0, 10] s, got {self.settle_timeout_s}")
        _check(self.settle_tolerance_rad < self.collision_error_rad <= 1.0, "collision_error_rad",
               f"must be above settle_tolerance_rad and at most 1 rad, got {self.collision_error_rad}")
        _check(0.0 <= self.backoff_s <= 2.0, "backoff_s", f"must be in [0, 2] s, got {self.backoff_s}")
        _check(1.0 <= self.holding_tune <= 10.0, "holding_tune", f"must be in [1, 10] (a factor on collision_error_rad), got {self.holding_tune}")


@dataclass(frozen=True)
class GripperControlConfig:
    """The parallel gripper in MuJoCo and how its sensor is read.

    The two fingers are coupled (one motor, as on the SmartGripper) and driven by position servos
    whose force is limited to the commanded grip force; once the fingers are blocked by an object they
    hold it with that force. Pad contacts: ``friction`` (sliding) [-], ``solref`` [time constant s,
    damping ratio], ``solimp`` [d0, dwidth, width m], ``condim``. The width sensor reads "an object
    between the fingers" when they stopped more than ``width_tolerance_m`` wider than commanded;
    they count as stopped below ``stall_speed_m_s``. Closing fingers that each stay ``block_lag_m`` / 2
    behind their set point (the gap ``block_lag_m`` behind it) are held apart by an object (moving
    freely they lag it by about kv / kp x their speed): the servo holds with the force limit from then on.
    """

    kp_n_per_m: float
    kv_ns_per_m: float
    friction: float
    solref: tuple[float, float]
    solimp: tuple[float, float, float]
    condim: int
    width_tolerance_m: float
    stall_speed_m_s: float
    block_lag_m: float  # [m] of the gap behind the set point while closing (half of it per finger): an object holds the fingers apart

    def __post_init__(self):
        _check(10.0 <= self.kp_n_per_m <= 1e5, "kp_n_per_m", f"must be in [10, 1e5] N/m, got {self.kp_n_per_m}")
        _check(0.0 <= self.kv_ns_per_m <= 1e3, "kv_ns_per_m", f"must be in [0, 1e3] N s/m, got {self.kv_ns_per_m}")
        _check(0.05 <= self.friction <= 2.0, "friction", f"must be in [0.05, 2.0], got {self.friction}")
        _check(0.0 < self.solref[0] <= 0.1 and 0.0 < self.solref[1] <= 10.0, "solref",
               f"needs [time constant in (0, 0.1] s, damping ratio in (0, 10]], got {list(self.solref)}")
        d0, d1, width = self.solimp
        _check(0.0 < d0 <= d1 < 1.0 and 0.0 < width <= 0.05, "solimp",
               f"needs [d0, dwidth, width] with 0 < d0 <= dwidth < 1 and width in (0, 0.05] m, got {list(self.solimp)}")
        _check(self.condim in (1, 3, 4, 6), "condim", f"must be one of 1, 3, 4, 6, got {self.condim}")
        _check(0.0 < self.width_tolerance_m <= 0.01, "width_tolerance_m", f"must be in (0, 0.01] m, got {self.width_tolerance_m}")
        _check(0.0 < self.stall_speed_m_s <= 0.02, "stall_speed_m_s", f"must be in (0, 0.02] m/s, got {self.stall_speed_m_s}")
        _check(0.0005 <= self.block_lag_m <= 0.02, "block_lag_m", f"must be in [0.0005, 0.02] m, got {self.block_lag_m}")


@dataclass(frozen=True)
class SuctionControlConfig:
    """When the suction cup seals (both backends), probed on the cup rim.

    ``rim_probes`` points on a circle of ``probe_radius_fraction`` x the cup radius are cast along the
    cup axis; a seal forms only when every probe hits the same non-porous object within ``seal_gap_m``
    of the cup face (the lip's reach), the hit points lie within ``flatness_m`` of their best-fit plane,
    and that plane is tilted at most ``max_tilt_rad`` from the cup face. The adhesion actuator then
    pulls with the hold force (robot.suction_hold_force) and nothing more. Cup contacts: ``solref``,
    ``solimp`` as for the gripper pads.
    """

    rim_probes: int
    probe_radius_fraction: float
    seal_gap_m: float
    flatness_m: float
    max_tilt_rad: float
    solref: tuple[float, float]
    solimp: tuple[float, float, float]

    def __post_init__(self):
        _check(4 <= self.rim_probes <= 128, "rim_probes", f"must be in [4, 128], got {self.rim_probes}")
        _check(0.5 <= self.probe_radius_fraction <= 1.0, "probe_radius_fraction", f"must be in [0.5, 1], got {self.probe_radius_fraction}")
        _check(0.0 < self.seal_gap_m <= 0.01, "seal_gap_m", f"must be in (0, 0.01] m, got {self.seal_gap_m}")
        _check(0.0 < self.flatness_m <= 0.005, "flatness_m", f"must be in (0, 0.005] m, got {self.flatness_m}")
        _check(0.0 <= self.max_tilt_rad <= 0.8, "max_tilt_rad", f"must be in [0, 0.8] rad, got {self.max_tilt_rad}")
        _check(0.0 < self.solref[0] <= 0.1 and 0.0 < self.solref[1] <= 10.0, "solref",
               f"needs [time constant in (0, 0.1] s, damping ratio in (0, 10]], got {list(self.solref)}")
        d0, d1, width = self.solimp
        _check(0.0 < d0 <= d1 < 1.0 and 0.0 < width <= 0.05, "solimp",
               f"needs [d0, dwidth, width] with 0 < d0 <= dwidth < 1 and width in (0, 0.05] m, got {list(self.solimp)}")


@dataclass(frozen=True)
class ControlConfig:
    """The arm backends: servo gains, motion supervision, gripper and suction models."""

    servo: ServoConfig
    tracking: TrackingConfig
    gripper: GripperControlConfig
    suction: SuctionControlConfig

# --- scene ---
@dataclass(frozen=True)
class FamilyWeightsConfig:
    """Relative frequency [-] of each object-library family in random scenes (0 leaves it out)."""

    small_thin: float
    wide_flat: float
    porous: float
    medium: float
    heavy: float

    def __post_init__(self):
        values = [getattr(self, f.name) for f in dataclasses.fields(self)]
        for f, v in zip(dataclasses.fields(self), values):
            _check(0.0 <= v <= 100.0, f.name, f"must be in [0, 100], got {v}")
        _check(sum(values) > 0.0, "small_thin", "at least one family weight must be positive")


@dataclass(frozen=True)
class SettleConfig:
    """Dropping a scene in MuJoCo until it is at rest (free bodies only; the arms hold home)."""

    timestep: float  # [s] physics step while settling (the world's own step is restored afterwards)
    min_time: float  # [s] simulated before rest is tested
    max_time: float  # [s] simulated at most per round
    rest_speed: float  # [m/s] every object slower than this (linear) ...
    rest_angular_speed: float  # [rad/s] ... and than this (angular) ...
    rest_time: float  # [s] ... for this long counts as at rest
    redrop_rounds: int  # times an object that fell off the table is dropped again at a free spot

    def __post_init__(self):
        _check(1e-4 <= self.timestep <= 0.01, "timestep", f"must be in [1e-4, 0.01] s, got {self.timestep}")
        _check(0.0 <= self.min_time <= self.max_time, "min_time", "must be in [0, max_time] s")
        _check(0.05 <= self.max_time <= 30.0, "max_time", f"must be in [0.05, 30] s, got {self.max_time}")
        _check(0.0 < self.rest_speed <= 0.5, "rest_speed", f"must be in (0, 0.5] m/s, got {self.rest_speed}")
        _check(0.0 < self.rest_angular_speed <= 10.0, "rest_angular_speed", f"must be in (0, 10] rad/s, got {self.rest_angular_speed}")
        _check(0.0 <= self.rest_time <= 5.0, "rest_time", f"must be in [0, 5] s, got {self.rest_time}")
        _check(0 <= self.redrop_rounds <= 20, "redrop_rounds", f"must be in [0, 20], got {self.redrop_rounds}")


@dataclass(frozen=True)
class SceneConfig:
    """Random cluttered scenes (``robot.scene.random_scene``) and scene loading.

    Object centres are sampled over the table but only where an arm can act: each object's footprint
    (its top-view bounding disc when dropped) lies wholly within ``reach_radius`` [m] of either shoulder
    (world xy of the shoulder axes; the envelope of the reach analysis, see
    ``benchmarks/results/reach_analysis.json`` and ``docs/reach_map.png``).
    """

    objects: int  # default number of objects in a random scene
    family_weights: FamilyWeightsConfig
    shoulder_left_xy: tuple[float, float]  # [m] world xy of the left shoulder (joint 1 axis)
    shoulder_right_xy: tuple[float, float]  # [m]
    reach_radius: float  # [m] object footprints lie within this of at least one shoulder
    edge_margin: float  # [m] least distance of an object centre from the table edge
    cluster_probability: float  # [-] chance that an object is placed against one already placed
    drop_clearance: float  # [m] vertical gap between an object and what lies under it when dropped
    max_tilt: float  # [rad] random tilt of an object from its resting orientation when dropped
    coacd_threshold: float  # [-] concavity threshold of the convex decomposition of mesh files
    settle: SettleConfig

    def __post_init__(self):
        _check(1 <= self.objects <= 60, "objects", f"must be in [1, 60], got {self.objects}")
        _check(0.1 <= self.reach_radius <= 1.5, "reach_radius", f"must be in [0.1, 1.5] m, got {self.reach_radius}")
        _check(0.0 <= self.edge_margin <= 0.2, "edge_margin", f"must be in [0, 0.2] m, got {self.edge_margin}")
        _check(0.0 <= self.cluster_probability <= 1.0, "cluster_probability", f"must be in [0, 1], got {self.cluster_probability}")
        _check(0.0 <= self.drop_clearance <= 0.2, "drop_clearance", f"must be in [0, 0.2] m, got {self.drop_clearance}")
        _check(0.0 <= self.max_tilt <= 1.6, "max_tilt", f"must be in [0, 1.6] rad, got {self.max_tilt}")
        _check(0.005 <= self.coacd_threshold <= 1.0, "coacd_threshold", f"must be in [0.005, 1] , got {self.coacd_threshold}")


@dataclass(frozen=True)
class SensorConfig:
    """From the overhead depth image to the scene point cloud (``perception.sensor.DepthSensor``).

    The camera itself (pose, resolution, field of view, range, noise) is ``world.camera``.
    """

    cloud_points: int  # points in the down-sampled cloud (farthest point sampling)
    crop_z: tuple[float, float]  # [m] world z range kept: the table volume (table top is z = 0)
    crop_margin: float  # [m] kept beyond the table's edges in x and y (negative: inside)
    fps_bucket_height: int  # [-] kd-tree height of fpsample's bucket sampler (speed vs. exactness)
    fps_input_stride: int = 1  # [px] farthest point sampling draws from every k-th pixel row and column

    def __post_init__(self):
        _check(1 <= self.cloud_points <= 1_000_000, "cloud_points", f"must be in [1, 1000000], got {self.cloud_points}")
        _check(len(self.crop_z) == 2 and self.crop_z[0] < self.crop_z[1], "crop_z", f"needs [z_min, z_max] with z_min < z_max, got {list(self.crop_z)}")
        _check(-0.1 <= self.crop_margin <= 0.2, "crop_margin", f"must be in [-0.1, 0.2] m, got {self.crop_margin}")
        _check(1 <= self.fps_bucket_height <= 16, "fps_bucket_height", f"must be in [1, 16], got {self.fps_bucket_height}")
        _check(1 <= self.fps_input_stride <= 8, "fps_input_stride", f"must be in [1, 8] px, got {self.fps_input_stride}")
# --- end scene ---
# --- proposals ---
# Analytic action proposals (perception/): normals, segmentation, grasp, suction and push proposals.
# Lengths [m], angles [deg] only where the key ends in _deg, scores in [0, 1].
SegmentationMethod = Literal["euclidean", "depth_edges", "oracle"]
SuctionMethod = Literal["seal", "normal_std"]
CupAxis = Literal["rim", "normal"]


@dataclass(frozen=True)
class NormalsConfig:
    """PCA surface normals over each point's nearest neighbours (same instance only when known)."""

    k_neighbors: int  # [-] neighbours per point, the point itself included
    max_radius: float  # [m] neighbours farther than this are ignored

    def __post_init__(self):
        _check(4 <= self.k_neighbors <= 64, "k_neighbors", f"must be in [4, 64], got {self.k_neighbors}")
        _check(0.003 <= self.max_radius <= 0.05, "max_radius", f"must be in [0.003, 0.05] m, got {self.max_radius}")


@dataclass(frozen=True)
class DepthEdgesConfig:
    """The ``depth_edges`` segmentation (perception/depth_edges.py): cuts of the organized depth image
    at depth jumps and concave creases, then segment merging."""

    low_height: float  # [m] pixels this high over the table, connected to ones above table_distance, are object
    smoothing_range: float  # [m] 3 x 3 neighbours within this depth of a pixel are averaged with it
    lever_length: float  # [m] image length on each side of a pixel pair over which the surface slopes are taken
    concave_deg: float  # [deg] a pair across a concave crease sharper than this is cut
    jump: float  # [m] a pair across a depth step larger than the slopes explain by this is cut
    max_gap: float  # [m] neighbouring pixels farther apart than this in 3-D are never connected
    seed_margin: float  # [-] pixels of a pair whose test statistic reaches this share of a cut threshold are not seeds
    merge_connected: float  # [-] adjacent segments whose shared boundary is more than this share connected merge
    fragment_area: float  # [m^2] smaller segments (image area) join the segment of their nearest pixels
    fragment_radius: float  # [m] how near (3-D) those pixels must be
    fragment_neighbours: int  # [-] nearest pixels that vote
    contain_min_area: float  # [m^2] a segment at least this large (image area) absorbs lower ones inside its footprint
    contain_share: float  # [-] the share of a lower segment's pixels inside the footprint for that
    rim_width: float  # [m] segments thinner than this (mean width) around a lower one are its rim (basket walls)
    rim_margin: float  # [m] how far outside the lower segment's footprint a rim may stand

    def __post_init__(self):
        _check(0.0 <= self.low_height <= 0.02, "low_height", f"must be in [0, 0.02] m, got {self.low_height}")
        _check(0.0 <= self.smoothing_range <= 0.02, "smoothing_range", f"must be in [0, 0.02] m, got {self.smoothing_range}")
        _check(0.0005 <= self.lever_length <= 0.02, "lever_length", f"must be in [0.0005, 0.02] m, got {self.lever_length}")
        _check(1.0 <= self.concave_deg <= 89.0, "concave_deg", f"must be in [1, 89] deg, got {self.concave_deg}")
        _check(0.0002 <= self.jump <= 0.05, "jump", f"must be in [0.0002, 0.05] m, got {self.jump}")
        _check(0.002 <= self.max_gap <= 0.1, "max_gap", f"must be in [0.002, 0.1] m, got {self.max_gap}")
        _check(0.0 < self.seed_margin <= 1.0, "seed_margin", f"must be in (0, 1], got {self.seed_margin}")
        _check(0.0 <= self.merge_connected < 1.0, "merge_connected", f"must be in [0, 1), got {self.merge_connected}")
        _check(0.0 <= self.fragment_area <= 0.01, "fragment_area", f"must be in [0, 0.01] m^2, got {self.fragment_area}")
        _check(0.0005 <= self.fragment_radius <= 0.05, "fragment_radius", f"must be in [0.0005, 0.05] m, got {self.fragment_radius}")
        _check(1 <= self.fragment_neighbours <= 64, "fragment_neighbours", f"must be in [1, 64], got {self.fragment_neighbours}")
        _check(0.0 < self.contain_min_area <= 0.1, "contain_min_area", f"must be in (0, 0.1] m^2, got {self.contain_min_area}")
        _check(0.0 < self.contain_share <= 1.0, "contain_share", f"must be in (0, 1], got {self.contain_share}")
        _check(0.0 <= self.rim_width <= 0.05, "rim_width", f"must be in [0, 0.05] m (0: off), got {self.rim_width}")
        _check(0.0 <= self.rim_margin <= 0.05, "rim_margin", f"must be in [0, 0.05] m, got {self.rim_margin}")


@dataclass(frozen=True)
class SegmentationConfig:
    """Instance segmentation: table removal, then cuts of the depth image at jumps and concave creases
    (``depth_edges``) or Euclidean clustering (``euclidean``); ``oracle``: simulator masks, ablations only."""

    method: SegmentationMethod
    table_distance: float  # [m] points closer than this to the fitted table plane are table
    table_fit_window: float  # [m] points with |z| below this take part in the table-plane fit
    cluster_tolerance: float  # [m] points closer than this join one instance
    min_cluster_points: int  # [-] smaller clusters are noise (counted in cloud points)
    use_image: bool  # cluster the organized XYZ image (denser than the cloud) when the observation has one
    image_voxel: float  # [m] the image's object points are voxelized to this before clustering
    image_cluster_tolerance: float  # [m] clustering distance on the voxelized image points
    side_merge_radius: float  # [m] an image cluster lying this close (in x, y) under another is its side face
    concave_cut_deg: float  # [deg] image edges across a concave crease sharper than this are cut (180: off)
    depth_edges: DepthEdgesConfig

    def __post_init__(self):
        _check(0.0005 <= self.table_distance <= 0.02, "table_distance", f"must be in [0.0005, 0.02] m, got {self.table_distance}")
        _check(self.table_distance <= self.table_fit_window <= 0.05, "table_fit_window", f"must be in [table_distance, 0.05] m, got {self.table_fit_window}")
        _check(0.002 <= self.cluster_tolerance <= 0.05, "cluster_tolerance", f"must be in [0.002, 0.05] m, got {self.cluster_tolerance}")
        _check(1 <= self.min_cluster_points <= 1000, "min_cluster_points", f"must be in [1, 1000], got {self.min_cluster_points}")
        _check(0.0005 <= self.image_voxel <= 0.01, "image_voxel", f"must be in [0.0005, 0.01] m, got {self.image_voxel}")
        _check(0.0 < self.concave_cut_deg <= 180.0, "concave_cut_deg", f"must be in (0, 180] deg, got {self.concave_cut_deg}")
        _check(0.0 <= self.side_merge_radius <= 0.02, "side_merge_radius", f"must be in [0, 0.02] m, got {self.side_merge_radius}")
        _check(self.image_voxel < self.image_cluster_tolerance <= 0.05, "image_cluster_tolerance", f"must be in (image_voxel, 0.05] m, got {self.image_cluster_tolerance}")


@dataclass(frozen=True)
class GraspProposalConfig:
    """Antipodal parallel-jaw grasps sampled on the cloud, collision-checked model-free against it."""

    samples: int  # [-] contact points sampled on the objects per scene
    min_samples_per_instance: int  # [-] so small objects get candidates too
    rotations: int  # [-] closing-axis angles about the approach over [0, pi)
    depths: tuple[float, ...]  # [m] fingertip depth beyond the sampled surface point along the approach
    top_down: bool  # also try the vertical approach at every sample (besides approach = -normal)
    centre_samples: bool  # one more sample per instance at the middle of its footprint, top height, approached straight down (a ring taken whole)
    max_approach_tilt_deg: float  # [deg] approaches tilted more than this from straight down are dropped
    friction: float  # [-] Coulomb friction coefficient of the antipodal test
    width_margin: float  # [m] wanted clearance per side between pad and contact when opening
    min_clearance: float  # [m] least clearance per side; contact width + 2 * this must fit the opening
    table_clearance: float  # [m] every fingertip corner stays this far above the table
    approach_distance: float  # [m] straight approach stroke whose swept volume must be free
    contact_band: float  # [m] points within this of the extreme along the closing axis form a contact
    side_view_angle_deg: float  # [deg] surfaces seen farther than this from face-on are observed sides
    pad_bins: int  # [-] bins across the pad width for the contact envelope
    min_points: int  # [-] least object points between the pads
    collision_voxel: float  # [m] voxel size of the cloud used for collision and contact tests
    nms_distance: float  # [m] non-maximum suppression radius
    nms_angle_deg: float  # [deg] non-maximum suppression angle (the gripper's pi symmetry included)
    min_score: float  # [-] proposals below this are dropped
    max_proposals: int  # [-] at most this many after NMS (best first)

    def __post_init__(self):
        _check(1 <= self.samples <= 20000, "samples", f"must be in [1, 20000], got {self.samples}")
        _check(0 <= self.min_samples_per_instance <= 1000, "min_samples_per_instance", f"must be in [0, 1000], got {self.min_samples_per_instance}")
        _check(1 <= self.rotations <= 64, "rotations", f"must be in [1, 64], got {self.rotations}")
        _check(len(self.depths) >= 1 and all(0.0 <= d <= 0.05 for d in self.depths), "depths", f"needs 1 or more depths in [0, 0.05] m, got {list(self.depths)}")
        _check(0.0 <= self.max_approach_tilt_deg <= 90.0, "max_approach_tilt_deg", f"must be in [0, 90] deg, got {self.max_approach_tilt_deg}")
        _check(0.05 <= self.friction <= 2.0, "friction", f"must be in [0.05, 2.0], got {self.friction}")
        _check(0.0 <= self.min_clearance <= self.width_margin <= 0.02, "width_margin", f"needs 0 <= min_clearance <= width_margin <= 0.02 m, got {self.min_clearance}, {self.width_margin}")
        _check(0.0 <= self.table_clearance <= 0.05, "table_clearance", f"must be in [0, 0.05] m, got {self.table_clearance}")
        _check(0.0 <= self.approach_distance <= 0.2, "approach_distance", f"must be in [0, 0.2] m, got {self.approach_distance}")
        _check(0.0005 <= self.contact_band <= 0.02, "contact_band", f"must be in [0.0005, 0.02] m, got {self.contact_band}")
        _check(0.0 < self.side_view_angle_deg < 90.0, "side_view_angle_deg", f"must be in (0, 90) deg, got {self.side_view_angle_deg}")
        _check(1 <= self.pad_bins <= 16, "pad_bins", f"must be in [1, 16], got {self.pad_bins}")
        _check(1 <= self.min_points <= 100, "min_points", f"must be in [1, 100], got {self.min_points}")
        _check(0.0005 <= self.collision_voxel <= 0.01, "collision_voxel", f"must be in [0.0005, 0.01] m, got {self.collision_voxel}")
        _check(0.0 <= self.nms_distance <= 0.2, "nms_distance", f"must be in [0, 0.2] m, got {self.nms_distance}")
        _check(0.0 <= self.nms_angle_deg <= 180.0, "nms_angle_deg", f"must be in [0, 180] deg, got {self.nms_angle_deg}")
        _check(0.0 <= self.min_score < 1.0, "min_score", f"must be in [0, 1), got {self.min_score}")
        _check(1 <= self.max_proposals <= 100000, "max_proposals", f"must be in [1, 100000], got {self.max_proposals}")


@dataclass(frozen=True)
class SuctionProposalConfig:
    """Per-point suction: the paper's seal score S = exp(-b sigma) cos(M, M1), or the Normal-STD baseline."""

    method: SuctionMethod
    ring_samples: int  # [-] points on the cup ring projected onto the surface
    b: float  # [1/m] the seal score's normalising constant (sigma in m)
    ring_search_radius: float  # [m] a ring point's ray takes surface points this close to it
    ring_max_depth: float  # [m] surface farther than this along the ray from the ring plane is a gap
    ring_max_warp: float  # [m] a rim bent out of plane by more than this leaks (the cup lip's conformance)
    ring_max_bump: float  # [m] a rim point farther than this from the fitted plane is a ridge under the lip: it leaks
    interior_ring: bool  # also require the surface under a ring at half the cup radius (no holes inside)
    normal_std_b: float  # [1/rad] Normal-STD baseline: score = exp(-normal_std_b * angular std of normals)
    threshold: float  # [-] the paper's u: points scoring above it are positive (proposals, labels)
    max_candidates: int  # [-] object points scored per scene (a random subset when there are more)
    cup_clearance: float  # [m] radial margin around the cup and tube for the collision test
    approach_distance: float  # [m] straight approach stroke whose swept volume must be free
    nms_distance: float  # [m] non-maximum suppression radius of the proposal list
    nms_angle_deg: float  # [deg] non-maximum suppression angle between approach axes
    max_proposals: int  # [-] at most this many after NMS (best first)
    edge_margin: float = 0.003  # [m] proposals only where a ring this much wider than the cup also lies on the face (the lip keeps clear of its edge)
    cup_axis: CupAxis = "rim"  # rim: the cup points along the fitted rim plane's normal M; normal: along the point's normal M1 (the paper's suction direction)
    max_lever: float = 0.025  # [m] a suction farther than this from its object's centroid (horizontally) is dropped: the weight's moment about a 10 mm cup peels it off (0: keep all)

    def __post_init__(self):
        _check(0.0 <= self.nms_angle_deg <= 180.0, "nms_angle_deg", f"must be in [0, 180] deg, got {self.nms_angle_deg}")
        _check(3 <= self.ring_samples <= 256, "ring_samples", f"must be in [3, 256], got {self.ring_samples}")
        _check(0.0 <= self.b <= 1e5, "b", f"must be in [0, 1e5] 1/m, got {self.b}")
        _check(0.0005 <= self.ring_search_radius <= 0.02, "ring_search_radius", f"must be in [0.0005, 0.02] m, got {self.ring_search_radius}")
        _check(0.001 <= self.ring_max_depth <= 0.05, "ring_max_depth", f"must be in [0.001, 0.05] m, got {self.ring_max_depth}")
        _check(0.0001 <= self.ring_max_warp <= 0.05, "ring_max_warp", f"must be in [0.0001, 0.05] m, got {self.ring_max_warp}")
        _check(0.0001 <= self.ring_max_bump <= 0.05, "ring_max_bump", f"must be in [0.0001, 0.05] m, got {self.ring_max_bump}")
        _check(0.0 <= self.normal_std_b <= 1000.0, "normal_std_b", f"must be in [0, 1000] 1/rad, got {self.normal_std_b}")
        _check(0.0 <= self.threshold < 1.0, "threshold", f"must be in [0, 1), got {self.threshold}")
        _check(1 <= self.max_candidates <= 100000, "max_candidates", f"must be in [1, 100000], got {self.max_candidates}")
        _check(0.0 <= self.cup_clearance <= 0.02, "cup_clearance", f"must be in [0, 0.02] m, got {self.cup_clearance}")
        _check(0.0 <= self.approach_distance <= 0.2, "approach_distance", f"must be in [0, 0.2] m, got {self.approach_distance}")
        _check(0.0 <= self.nms_distance <= 0.2, "nms_distance", f"must be in [0, 0.2] m, got {self.nms_distance}")
        _check(0.0 <= self.edge_margin <= 0.02, "edge_margin", f"must be in [0, 0.02] m (0: none), got {self.edge_margin}")
        _check(0.0 <= self.max_lever <= 0.5, "max_lever", f"must be in [0, 0.5] m (0: no limit), got {self.max_lever}")
        _check(1 <= self.max_proposals <= 100000, "max_proposals", f"must be in [1, 100000], got {self.max_proposals}")


@dataclass(frozen=True)
class PushProposalConfig:
    """Rule-based pushes (paper III-C) for objects no prehensile proposal serves with a reachable arm."""

    center: tuple[float, float] | None  # [m] scene centre in world x, y the pushes aim at (null: the table centre)
    protect_distance: float  # [m] gap between the tool and the object's far side at the stroke start
    height: float  # [m] height of the tool's lowest point above the table during the stroke, at most (half the object's height, when lower)
    min_height: float  # [m] ... and at least
    raise_height: float  # [m] out of reach at the push height, the tool's lowest point at half the object's height up to this (0: never)
    stroke_step: float  # [m] stroke lengths are tried in steps of this
    max_stroke: float  # [m] longest stroke
    overshoot: float  # [m] pushed this much farther than the first length that reaches
    direction_offsets_deg: tuple[float, ...]  # [deg] tried turns of the direction toward the centre
    band_directions: bool  # also try pushing straight toward the picking arm's side (world +-y)
    tilts_deg: tuple[float, ...]  # [deg] tool tilts tried (0 = top down)
    tilt_leans: tuple[str, ...]  # how a tilted tool leans, in the order tried: shoulder (its top toward the shoulder) | stroke (its tip ahead along the push)
    path_clearance: float  # [m] the swept tool and object must stay this far from other instances
    plough_factor: float  # [-] score factor of a push that shoves neighbours along (0: never proposed)
    max_setback: float  # [m] a tool start that would come down on a neighbour moves back behind it, at most this far (a shove; 0: never)
    table_margin: float  # [m] the pushed object must stay this far inside the table edges
    top_k_reach: int  # [-] proposals per instance and tool checked for reach

    def __post_init__(self):
        _check(0.0 <= self.plough_factor <= 1.0, "plough_factor", f"must be in [0, 1], got {self.plough_factor}")
        _check(0.0 <= self.max_setback <= 0.2, "max_setback", f"must be in [0, 0.2] m, got {self.max_setback}")
        _check(self.center is None or len(self.center) == 2, "center", "needs [x, y] or null")
        _check(0.0 <= self.protect_distance <= 0.1, "protect_distance", f"must be in [0, 0.1] m, got {self.protect_distance}")
        _check(0.0 <= self.height <= 0.1, "height", f"must be in [0, 0.1] m, got {self.height}")
        _check(0.0 <= self.min_height <= self.height, "min_height", f"must be in [0, height = {self.height}] m, got {self.min_height}")
        _check(0.0 <= self.raise_height <= 0.1, "raise_height", f"must be in [0, 0.1] m, got {self.raise_height}")
        _check(0.005 <= self.stroke_step <= 0.1, "stroke_step", f"must be in [0.005, 0.1] m, got {self.stroke_step}")
        _check(self.stroke_step <= self.max_stroke <= 1.0, "max_stroke", f"must be in [stroke_step, 1.0] m, got {self.max_stroke}")
        _check(0.0 <= self.overshoot <= 0.2, "overshoot", f"must be in [0, 0.2] m, got {self.overshoot}")
        _check(len(self.direction_offsets_deg) >= 1 and all(abs(a) <= 90.0 for a in self.direction_offsets_deg), "direction_offsets_deg", "needs 1 or more angles in [-90, 90] deg")
        _check(len(self.tilts_deg) >= 1 and all(0.0 <= t <= 75.0 for t in self.tilts_deg), "tilts_deg", "needs 1 or more tilts in [0, 75] deg")
        _check(len(self.tilt_leans) >= 1 and all(v in ("shoulder", "stroke") for v in self.tilt_leans), "tilt_leans",
               f"needs 1 or more of shoulder, stroke, got {list(self.tilt_leans)}")
        _check(0.0 <= self.path_clearance <= 0.05, "path_clearance", f"must be in [0, 0.05] m, got {self.path_clearance}")
        _check(0.0 <= self.table_margin <= 0.1, "table_margin", f"must be in [0, 0.1] m, got {self.table_margin}")
        _check(1 <= self.top_k_reach <= 100, "top_k_reach", f"must be in [1, 100], got {self.top_k_reach}")


@dataclass(frozen=True)
class LabelsConfig:
    """Dense training labels from the ground-truth meshes (perception.labels)."""

    grasp_samples_per_object: int  # [-] first contacts sampled on each mesh
    grasp_approaches: int  # [-] approach directions tried about each antipodal axis
    grasp_offsets: tuple[float, ...]  # [m] TCP moved back along the approach from the contacts' midpoint
    suction_spacing: float  # [m] spacing of the dense mesh samples scored for suction
    scene_spacing: float  # [m] spacing of the clutter's surface samples for the collision tests
    label_radius: float  # [m] a visible point takes the labels of mesh labels this close

    def __post_init__(self):
        _check(1 <= self.grasp_samples_per_object <= 100000, "grasp_samples_per_object", f"must be in [1, 100000], got {self.grasp_samples_per_object}")
        _check(1 <= self.grasp_approaches <= 72, "grasp_approaches", f"must be in [1, 72], got {self.grasp_approaches}")
        _check(len(self.grasp_offsets) >= 1 and all(0.0 <= o <= 0.04 for o in self.grasp_offsets), "grasp_offsets", "needs 1 or more offsets in [0, 0.04] m")
        _check(0.0005 <= self.suction_spacing <= 0.01, "suction_spacing", f"must be in [0.0005, 0.01] m, got {self.suction_spacing}")
        _check(0.0005 <= self.scene_spacing <= 0.01, "scene_spacing", f"must be in [0.0005, 0.01] m, got {self.scene_spacing}")
        _check(0.0005 <= self.label_radius <= 0.03, "label_radius", f"must be in [0.0005, 0.03] m, got {self.label_radius}")


@dataclass(frozen=True)
class ProposalsConfig:
    """Analytic proposals: ``perception.scorer.AnalyticScorer`` and the ``pgs propose`` command."""

    normals: NormalsConfig
    segmentation: SegmentationConfig
    grasp: GraspProposalConfig
    suction: SuctionProposalConfig
    push: PushProposalConfig
    labels: LabelsConfig
    draw_top_k: int  # [-] proposals of each kind drawn in proposals.png

    def __post_init__(self):
        _check(0 <= self.draw_top_k <= 1000, "draw_top_k", f"must be in [0, 1000], got {self.draw_top_k}")
# --- end proposals ---


# --- mission ---
@dataclass(frozen=True)
class CarrySpeedConfig:
    """Fractions (0, 1] of joint limits while carrying, per action: a gripper squeezes, a suction cup only pulls."""

    grasp: float
    suction: float

    def __post_init__(self):
        for name in ("grasp", "suction"):
            v = getattr(self, name)
            _check(0.05 <= v <= 1.0, name, f"must be in [0.05, 1] (a fraction of the joint limits), got {v}")


@dataclass(frozen=True)
class ShallowGripConfig:
    """A gentler carry for a grasp whose pads hold the object by less than ``depth_m`` [m] along the
    approach (a wire clip lying flat, held at the fingertips' edge: it creeps out of the pads under the
    carry's accelerations): ``speed`` of the acceleration and jerk limits, ``velocity`` of the
    velocity limits (each at most the carry's own)."""

    depth_m: float
    speed: float
    velocity: float

    def __post_init__(self):
        _check(0.0 <= self.depth_m <= 0.05, "depth_m", f"must be in [0, 0.05] m (0: off), got {self.depth_m}")
        for name in ("speed", "velocity"):
            v = getattr(self, name)
            _check(0.05 <= v <= 1.0, name, f"must be in [0.05, 1] (a fraction of the joint limits), got {v}")


@dataclass(frozen=True)
class MissionConfig:
    """The clearing mission (executive/mission.py and the behavior tree's leaves)."""

    approach_distance: float  # [m] pre-pose back along the tool z before the straight approach
    ik_time_budget_ms: float  # [ms] IK budget of the mission's plans (at least planning.ik's): a ceiling, ik_max_starts is what binds
    ik_max_starts: int  # [-] IK starts per pose in the mission's plans (0: planning.ik's): the same decisions on a busy machine
    max_revivals: int  # [-] times a given-up object is taken up again when nothing else is left (budget permitting)
    lift_height: float  # [m] straight lift after the tool engaged
    lift_to_carry_height: bool  # the lift goes straight on up to the carry's height when that line is free
    lift_check: bool  # selection keeps a candidate only when the arm can lift straight up from its pose (IK along the line, the robot and the table)
    carry_speed: "CarrySpeedConfig"  # fractions of the acceleration and jerk limits while holding an object, per action
    carry_velocity: "CarrySpeedConfig"  # fractions of the velocity limits while holding an object (the object feels the accelerations, not the cruise)
    shallow_grip: "ShallowGripConfig"  # a gentler carry for objects the pads hold by only a few mm
    carry_max_tilt_deg: float  # [deg] joint paths to the bin keep the tool within this of pointing down (or its tilt after the lift)
    carry_via_x: float  # [m] a straight carry to the bin that passes too near the body goes out along y at least this far forward first
    push_speed: float  # fraction (0, 1] of the joint limits for push strokes
    gripper_preopen_margin: float  # [m] opening beyond the proposal's width while approaching
    suction_standoff: float  # [m] the cup face stops this far short of the perceived surface
    height_preference: float  # ranking factor 1 + this x (object top height / 0.1 m)
    centre_sigma: float  # [m] ranking weight exp(-d^2 / 2 sigma^2) of the tool's distance d from the object centre
    max_unsealed_suctions: int  # suction attempts on an object in which no vacuum built (the cup at its pose), then no more suction on it
    max_failed_attempts_per_object: int  # failed attempts after which an object is given up
    max_candidates: int  # prehensile proposals tried with IK + a plan per selection
    max_unmapped_candidates: int  # then this many the reachability map calls out of reach
    max_push_candidates: int  # push proposals tried with a plan per selection
    max_pushes_per_object: int  # the paper: at most 2, then the object is given up
    held_radius: float  # [m] the held object's box is made of its points within this of the tool (xy)
    bin_lid: bool  # an approach that starts over the arm's bin plans with a lid just under the tool (the pile there is unseen)
    bin_piles: bool  # approaches, pushes and retracts that do not start over a bin plan around the pile delivered there (Mission.pile_top); off by default
    push_start_solutions: int  # IK solutions of a push's start tried until the stroke can be followed
    push_approach: float  # [m] the tool comes down onto the push start from this high
    push_retreat: float  # [m] lift after a push stroke
    push_min_motion: float  # [m] a stroke the arm can follow only part of the way is cut there if the object still moves this far (0: never cut)
    retreat_height: float  # [m] lift after a failed attempt
    track_radius: float  # [m] an instance within this of a remembered object (xy) is that object
    release_opening: float  # [m] the gripper's release opens this much wider than the held object
    release_wait_s: float  # [s] after a release over the bin the arm stays still this long (the object falls clear); the mission goes on
    place_overlap: bool  # a carry to the bin that has left the camera's view for good goes on while the next cycle perceives and acts
    pick_overlap: bool  # a carry goes on from its start while the next cycle goes on with the latest capture where the carrying arm hides nothing that changed, and the other arm picks
    busy_arm_rank: float  # with pick_overlap, the ranking's factor for candidates of an arm whose carry goes on in the background
    retract_overlap: bool  # an arm going home that has left the camera's view for good goes on while the cycle perceives and acts
    engage_timeout_s: float  # [s] longest wait for the tool to close / seal
    pictures: bool  # save a picture per perception step
    settle_interval_s: float  # [s] between the depth frames that must agree before a capture
    settle_depth_change: float  # [m] a pixel changed when its depth moved more than this
    settle_max_pixels: int  # the scene is still when at most this many pixels changed
    settle_max_frames: int  # capture anyway after this many frames
    carry_over: bool  # a still scene that differs from the latest capture's only where instances were taken away goes on with that capture
    carry_over_fraction: float  # an instance is taken away when this fraction of its points' pixels changed and show the table
    carry_over_radius: float  # [m] a changed pixel must lie this close (xy) to a taken-away instance's point
    carry_over_moved_fraction: float  # an instance with more than this fraction of its points' pixels changed (not taken away) moved
    attempt_budgets: tuple[tuple[int, int], ...]  # (objects, budget) pairs of the paper's protocol
    extra_attempts: int  # budget for other object counts: N + this

    def __post_init__(self):
        for name in ("approach_distance", "lift_height", "push_approach", "push_retreat", "retreat_height"):
            v = getattr(self, name)
            _check(0.0 <= v <= 0.3, name, f"must be in [0, 0.3] m, got {v}")
        _check(5.0 <= self.carry_max_tilt_deg <= 180.0, "carry_max_tilt_deg", f"must be in [5, 180] deg (180: no constraint), got {self.carry_max_tilt_deg}")
        _check(0.0 <= self.carry_via_x <= 1.0, "carry_via_x", f"must be in [0, 1] m (world x of the detour's corner), got {self.carry_via_x}")
        _check(0.05 <= self.push_speed <= 1.0, "push_speed", f"must be in [0.05, 1] (a fraction of the joint limits), got {self.push_speed}")
        _check(0 <= self.max_revivals <= 100, "max_revivals", f"must be in [0, 100], got {self.max_revivals}")
        _check(0 <= self.ik_max_starts <= 10000, "ik_max_starts", f"must be in [0, 10000] (0: planning.ik.max_starts), got {self.ik_max_starts}")
        _check(0.1 <= self.ik_time_budget_ms <= 10000.0, "ik_time_budget_ms", f"must be in [0.1, 10000] ms, got {self.ik_time_budget_ms}")
        _check(1 <= self.max_unsealed_suctions <= 10, "max_unsealed_suctions", f"must be in [1, 10], got {self.max_unsealed_suctions}")
        _check(0.0 <= self.gripper_preopen_margin <= 0.03, "gripper_preopen_margin", f"must be in [0, 0.03] m, got {self.gripper_preopen_margin}")
        _check(0.0 <= self.suction_standoff <= 0.01, "suction_standoff", f"must be in [0, 0.01] m, got {self.suction_standoff}")
        _check(0.0 <= self.height_preference <= 10.0, "height_preference", f"must be in [0, 10], got {self.height_preference}")
        _check(0.001 <= self.centre_sigma <= 1.0, "centre_sigma", f"must be in [0.001, 1] m, got {self.centre_sigma}")
        _check(1 <= self.max_failed_attempts_per_object <= 100, "max_failed_attempts_per_object",
               f"must be in [1, 100], got {self.max_failed_attempts_per_object}")
        _check(0 <= self.max_unmapped_candidates <= 100, "max_unmapped_candidates", f"must be in [0, 100], got {self.max_unmapped_candidates}")
        _check(1 <= self.max_candidates <= 100, "max_candidates", f"must be in [1, 100], got {self.max_candidates}")
        _check(1 <= self.max_push_candidates <= 50, "max_push_candidates", f"must be in [1, 50], got {self.max_push_candidates}")
        _check(0 <= self.max_pushes_per_object <= 10, "max_pushes_per_object", f"must be in [0, 10], got {self.max_pushes_per_object}")
        _check(1 <= self.push_start_solutions <= 20, "push_start_solutions", f"must be in [1, 20], got {self.push_start_solutions}")
        _check(0.0 <= self.push_min_motion <= 0.3, "push_min_motion", f"must be in [0, 0.3] m, got {self.push_min_motion}")
        _check(0.01 <= self.held_radius <= 0.3, "held_radius", f"must be in [0.01, 0.3] m, got {self.held_radius}")
        _check(0.005 <= self.track_radius <= 0.2, "track_radius", f"must be in [0.005, 0.2] m, got {self.track_radius}")
        _check(0.01 <= self.settle_interval_s <= 2.0, "settle_interval_s", f"must be in [0.01, 2] s, got {self.settle_interval_s}")
        _check(0.0005 <= self.settle_depth_change <= 0.1, "settle_depth_change", f"must be in [0.0005, 0.1] m, got {self.settle_depth_change}")
        _check(0 <= self.settle_max_pixels <= 100000, "settle_max_pixels", f"must be in [0, 100000], got {self.settle_max_pixels}")
        _check(1 <= self.settle_max_frames <= 100, "settle_max_frames", f"must be in [1, 100], got {self.settle_max_frames}")
        _check(0.5 <= self.carry_over_fraction <= 1.0, "carry_over_fraction", f"must be in [0.5, 1], got {self.carry_over_fraction}")
        _check(0.0 <= self.carry_over_moved_fraction <= 0.5, "carry_over_moved_fraction",
               f"must be in [0, 0.5], got {self.carry_over_moved_fraction}")
        _check(0.001 <= self.carry_over_radius <= 0.05, "carry_over_radius", f"must be in [0.001, 0.05] m, got {self.carry_over_radius}")
        _check(0.002 <= self.release_opening <= 0.05, "release_opening", f"must be in [0.002, 0.05] m, got {self.release_opening}")
        _check(0.0 <= self.release_wait_s <= 5.0, "release_wait_s", f"must be in [0, 5] s, got {self.release_wait_s}")
        _check(0.0 < self.busy_arm_rank <= 1.0, "busy_arm_rank", f"must be in (0, 1], got {self.busy_arm_rank}")
        _check(0.1 <= self.engage_timeout_s <= 10.0, "engage_timeout_s", f"must be in [0.1, 10] s, got {self.engage_timeout_s}")
        _check(all(len(p) == 2 and p[0] >= 1 and p[1] >= 1 for p in self.attempt_budgets), "attempt_budgets",
               "needs [objects, budget] pairs of positive integers")
        _check(0 <= self.extra_attempts <= 100, "extra_attempts", f"must be in [0, 100], got {self.extra_attempts}")

    def attempt_budget(self, objects: int) -> int:
        """The prehensile-attempt budget for a scene of ``objects`` (19/22/25 for 14/17/20, else N + extra)."""
        return dict(self.attempt_budgets).get(objects, objects + self.extra_attempts)
# --- end mission ---
