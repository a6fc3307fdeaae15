# PGS shipped defaults. Override any subset with `pgs ... --config FILE`; `pgs config show` prints the
# effective settings. Units: m, rad, s, kg, N (deg only where a key says so).

robot:
  backend: mujoco                  # mujoco | kinematic
  tools: {left: suction, right: gripper}   # gripper | suction per arm
  suction_cup_radius: 0.010        # [m]
  suction_hold_force: 15.0         # [N] at a perfect seal: a 20 mm cup at 50 kPa vacuum holds 15.7 N
  gripper_force: 20.0              # [N] finger force limit (ABB maximum 20 N)
  # Arms folded beside the body, out of the overhead camera's view and clear of each other
  # (found by benchmarks/reach_analysis.py). Kinematic order 1, 2, 7, 3, 4, 5, 6 [rad].
  home:
    left:  [0.209, -2.016, 1.791, 1.04, -4.017, 0.952, 2.332]
    right: [-0.209, -2.016, -1.791, 1.04, 4.017, 0.952, -2.332]

world:
  # The wide table: sized from the reach analysis (benchmarks/reach_analysis.py, picture in the
  # README): a centre band both arms reach top-down, a band on each side only that side's arm
  # reaches, and outer strips that only a tilted push stroke reaches.
  table: {size: [0.36, 1.20], center: [0.37, 0.0], thickness: 0.04, friction: 0.8}
  camera:
    position: [0.62, 0.0, 1.30]    # [m] above the table top, looking straight down
    resolution: [1032, 772]        # [px] PhoXi M native
    fovy_deg: 45.0                 # [deg] across the 772 rows
    near: 0.3
    far: 2.0
    noise: {enabled: true, depth_std: 0.0005, edge_dropout: 0.3, edge_threshold: 0.01, quantization: 0.0001}
  dropoff:
    left: [0.04, 0.40]             # [m] bin centre, beside the table near the robot
    right: [0.04, -0.40]
    release_height: 0.20
    bin_size: [0.16, 0.16, 0.08]     # [m] walls high enough that a dropped object does not bounce out

sim:
  timestep: 0.002                  # [s]
  control_rate_hz: 250.0           # [Hz]

planning:
  ik:
    solver: placo                  # placo | pinocchio
    time_budget_ms: 5.0            # [ms] per pose: all starts and tool alternatives together
    tol_position: 0.0001           # [m]
    tol_rotation: 0.001            # [rad]
    max_iterations: 60             # per start
    damping: 0.0001                # Levenberg-Marquardt damping (pinocchio)
    max_step: 0.5                  # [rad] per iteration
    library_seeds: 12              # nearest seed-library configurations tried after the caller's seed
    self_collision_margin: 0.005   # [m] placo self-collision constraint
    min_conditioning: 0.02         # prefer solutions whose smallest Jacobian singular value is above this (not at a wrist singularity)
    min_limit_margin: 0.05         # [rad] prefer solutions at least this far from every joint limit
    max_starts: 0                  # starts per pose (0: as many as time_budget_ms allows)
  planner:
    name: RRTConnect
    max_iterations: 20000          # planner iterations to find a path (~1 s on a 2-core machine; a path takes 1-1000): the budget
                                   # that decides, so a seed gives the same path on an idle or a busy machine
    time_budget_s: 10.0            # [s] wall-time ceiling to find a path: a safety net only
    simplify_rounds: 8             # shortcut rounds to shorten it (stops early when a round changes nothing)
    simplify_time_s: 1.0           # [s] wall-time ceiling to shorten it (a safety net: ~5 ms typical, 60 ms seen)
    resolution: 0.02               # [rad] motion-validation step (max over joints)
    range: 0.0                     # [rad] extension length (0: OMPL's default)
    direct_first: true             # try the straight joint-space segment before OMPL
  collision:
    octree_resolution: 0.01        # [m] scene octree leaf size
    table_clearance: 0.004         # [m] cloud points lower than this are table, covered by the table box
    padding: 0.005                 # [m] margin to the bins and the scene
    table_padding: 0.0005          # [m] margin to the table top (known exactly; fingertips go within 1 mm of it, proposals.grasp.table_clearance)
    robot_filter_margin: 0.01      # [m] cloud points this close to the robot are the robot itself
    allow_radius: 0.07             # [m] target neighbourhood (horizontal radius) the tool may touch (covers the gripper housing) ...
    allow_distance: 0.06           # [m] ... during the last centimetres of an approach (fingers reach 22 mm past the TCP)
    sample_pairs: 4000             # random configurations per arm to find never-colliding link pairs
  reachability:
    library_size: 100000           # random valid configurations per arm (IK seeds, map seeds)
    step: 0.04                     # [m] map grid step in x and y
    margin: 0.08                   # [m] map extends this far beyond the table edges
    z_levels: [0.005, 0.02, 0.035, 0.05, 0.08, 0.12, 0.20]   # [m] TCP heights: dense near the table, where pushes (0.004-0.01) and grasps (0.02-0.05) go and reach changes fast with height
    tilts_deg: [0.0, 30.0, 60.0]   # [deg] approach tilt from straight down
    azimuths: 8                    # per non-zero tilt
    yaw_bins: 4                    # gripper yaws over 180 deg
    iterations: 40                 # batched IK iterations per seed round
    seed_rounds: 3                 # seed rounds per cell
  cartesian:
    step: 0.005                    # [m] waypoint spacing along a tool line
    max_joint_step: 0.3            # [rad] continuity: largest joint change between waypoints (5 mm apart)
    approach_distance: 0.08        # [m] pre-pose offset back along the tool z for picks
    lift_distance: 0.10            # [m]
  timing:
    retimer: toppra                # toppra (time-optimal) | ruckig (jerk-limited, stops at waypoints)
    gridpoints: 60                 # TOPPRA grid points (at least; corners add more)
    limit_margin: 0.975            # TOPPRA plans with this fraction of each limit (grid discretization overshoots ~2 %)
    max_deviation: 0.01            # [rad] smoothed path vs planned polyline

limits: {velocity_scale: 1.0, acceleration_scale: 1.0, jerk_scale: 1.0, tolerance: 0.001}

# --- backend ---
control:
  # Arm joint servos of the simulated controller (MuJoCo backend), plus the inverse-dynamics torque
  # feed-forward of the reference: the TCP tracks jerk-limited trajectories within a fraction of a mm.
  servo: {kp_big_nm_per_rad: 3000.0, kv_big_nms_per_rad: 120.0, kp_wrist_nm_per_rad: 600.0,
          kv_wrist_nms_per_rad: 15.0, armature_big_kgm2: 0.1, armature_wrist_kgm2: 0.02,
          damping_nms_per_rad: 0.5, feedforward: true}
  # Motion supervision (both backends): start within 0.02 rad of the arm; done when within 1 mrad
  # and below 0.02 rad/s after the last sample (at most 0.5 s later, else blocked); a joint error
  # above 5 mrad (the servos track within ~0.05 mrad; a light brush past a neighbour stays below) means something is in the way: the arm stops
  # and backs off along its path by 0.15 s of it.
  # While the tool holds an object the threshold is holding_tune x 5 mrad: the held load is not in the
  # feed-forward. Sixteen seeds at a55327a, contacts logged where supervision stopped a lift or a carry
  # to the bin: 6 of 7 had nothing touching but the held object and the tool (the wrist lagging 5.1-8.9
  # mrad as the lift set off, or braking into the bin), 1 a held bottle against the robot's body.
  tracking: {start_tolerance_rad: 0.02, settle_tolerance_rad: 0.001, settle_speed_rad_s: 0.02,
             settle_timeout_s: 0.5, collision_error_rad: 0.005, backoff_s: 0.15, holding_tune: 2.0}
  # Coupled fingers, force-limited position servos; pad contacts (stiff, elliptic cones are on).
  gripper: {kp_n_per_m: 2000.0, kv_ns_per_m: 40.0, friction: 0.8, solref: [0.004, 1.0],
            solimp: [0.95, 0.99, 0.001], condim: 4, width_tolerance_m: 0.002, stall_speed_m_s: 0.002,
            block_lag_m: 0.003}
  # block_lag_m: free fingers lag the set point by kv / kp x 25 mm/s each, 1 mm of the gap; 3 mm behind
  # it, each finger 1.5 mm (each pad pressing with 3 N), an object holds them apart. Waiting for them
  # to be still instead took up to 0.3 s longer: pads on a small box bounce by +-1 mm until the set
  # point is closed.
  # Suction seal probe on the rim: 16 rays at 0.9 x the cup radius, all on one non-porous object,
  # within 4 mm of the cup face (the reach of a bellows lip: it stretches to meet the surface, which
  # absorbs the sensor's depth error), planar within 0.5 mm, tilted at most 0.26 rad (15 deg).
  suction: {rim_probes: 16, probe_radius_fraction: 0.9, seal_gap_m: 0.004, flatness_m: 0.0005,
            max_tilt_rad: 0.26, solref: [0.004, 1.0], solimp: [0.95, 0.99, 0.001]}

# --- scene ---
scene:
  objects: 14                      # default object count of a random scene (the paper: 14, 17, 20)
  # Relative frequency of each object-library family (`pgs objects` lists them).
  family_weights: {small_thin: 1.0, wide_flat: 1.0, porous: 0.8, medium: 1.0, heavy: 0.3}
  # Every object's footprint (the top-view disc of its bounding box when dropped) lies within
  # reach_radius of a shoulder (joint-1 axis, yumi.yaml). From benchmarks/results/reach_analysis.json:
  # the one-arm top-down bands end 0.49-0.54 m from the shoulder, the tilted-push strip 0.52-0.59 m.
  # An object beyond the top-down band must be pushed inward, and the push starts behind it: the tool
  # (half-width ~1 cm) a protecting 2 cm beyond the object's far edge, so the far edge may lie at most
  # ~0.54 m out. Until the eleventh session the rule was "centre within 0.55 m": over forty missions
  # (code b9381b1) 98 % of the objects whose far edge lay within 0.45 m were removed, 79-86 % at
  # 0.50-0.54 m, 67 % at 0.54-0.58 m and 8 % at 0.58-0.60 m. 0.50 m on the centre (twenty seeds, an
  # earlier session) left fewer objects but made scenes more cluttered.
  shoulder_left_xy: [0.054, 0.0725]   # [m]
  shoulder_right_xy: [0.054, -0.0725] # [m]
  reach_radius: 0.54               # [m]
  edge_margin: 0.03                # [m] object centre to table edge, at least
  cluster_probability: 0.45        # [-] chance to drop an object against (or onto) one already placed
  drop_clearance: 0.004            # [m] gap under an object when it is dropped
  max_tilt: 0.15                   # [rad] random tilt from the resting orientation when dropped
  coacd_threshold: 0.05            # [-] convex decomposition of `shape: mesh` files (cached)
  settle:
    timestep: 0.0015               # [s] (3 steps per contact time constant of objects, robot.objects)
    min_time: 0.15                 # [s] simulated before rest is tested
    max_time: 3.0                  # [s] per round
    rest_speed: 0.01               # [m/s]
    rest_angular_speed: 0.2        # [rad/s]
    rest_time: 0.06                # [s] below both speeds this long = at rest
    redrop_rounds: 3               # an object that fell off the table is dropped again (seeded)

sensor:
  cloud_points: 16384              # farthest-point down-sampling of the table-volume cloud
  crop_z: [-0.005, 0.30]           # [m] world z kept (the table top is z = 0)
  crop_margin: 0.03                # [m] kept beyond the table edges in x and y: an object lying over an edge is seen whole (cropped at the edge, a grasp planned on the part over the table landed its pads on the rest); the bins stay out (x <= 0.124 m, the edge at 0.19 m)
  fps_bucket_height: 7             # fpsample bucket kd-tree height (7: fast, near-exact)
  fps_input_stride: 1              # [px] the sampling draws from every k-th pixel row and column (while those hold 2 points per
                                   # sample). 2: 2.8 mm apart on the table, finer than the 16,384 points' ~4 mm, and 2.6x faster (80
                                   # vs 210 ms a capture); forty missions and the bench's nine PGS runs pooled it removed 672 of 713
                                   # objects (680 with 1), 643 picks in 720 attempts (669 in 742), and thin parts between the grid's
                                   # pixels go missing (the largest gap to the table volume's pixels 4.2 -> 8.8 mm): not kept
# --- end scene ---
# --- proposals ---
# Analytic action proposals (perception/; `pgs propose`). Lengths [m]; angles [deg] where the key says so.
proposals:
  normals: {k_neighbors: 16, max_radius: 0.015}
  segmentation:
    method: depth_edges            # depth_edges | euclidean | oracle (the simulator's masks: ablations only)
    table_distance: 0.004          # [m] closer than this to the fitted table plane = table
    table_fit_window: 0.01         # [m]
    cluster_tolerance: 0.009       # [m] ~1.5x the 16,384-point cloud's spacing over the table
    min_cluster_points: 8
    use_image: true                # cluster the organized XYZ image when there is one (denser than the cloud)
    image_voxel: 0.0025            # [m]
    image_cluster_tolerance: 0.005 # [m]
    side_merge_radius: 0.003       # [m] a cluster under another's rim (a steep side face seen edge-on) joins it
    concave_cut_deg: 180.0         # 180 = off; 20-30 cuts concave creases between touching objects (+3 of 96 objects, +100 ms)
    depth_edges:                   # perception/depth_edges.py (benchmarks/results/segmentation.md)
      low_height: 0.0015           # [m] hysteresis: pixels this high connected to ones above table_distance are object
      smoothing_range: 0.002       # [m] 3x3 depth averaging within this (4 x the sensor's 0.5 mm noise)
      lever_length: 0.004          # [m] slopes on each side of a pixel pair over up to this (3 pixels of 1.4 mm)
      concave_deg: 35.0            # [deg] cut across concave creases sharper than this
      jump: 0.002                  # [m] cut across depth steps the slopes do not explain by this
      max_gap: 0.012               # [m] pixels farther apart (3-D) are never connected
      seed_margin: 0.5             # seeds leave out pixels of pairs past half a cut threshold (weak leaks do not join seeds)
      merge_connected: 0.5         # adjacent segments merge when more than this share of their boundary is connected
      fragment_area: 4.0e-5        # [m^2] smaller segments (~20 pixels) join the nearest larger one
      fragment_radius: 0.004       # [m]
      fragment_neighbours: 8
      contain_min_area: 3.0e-4     # [m^2] a segment this large (~150 pixels) absorbs lower ones inside its footprint (basket floors)
      contain_share: 0.8
      rim_width: 0.009             # [m] thinner segments standing around a lower one are its rim (basket walls; 0: off)
      rim_margin: 0.012            # [m] a rim may stand this far outside the lower segment's footprint
  grasp:
    samples: 400                   # contact points sampled on the objects
    min_samples_per_instance: 12
    rotations: 8                   # closing-axis angles over [0, pi) (22.5 deg apart)
    depths: [0.01, 0.02, 0.03]     # [m] fingertips beyond the sampled surface point (plus the deepest the table allows)
    top_down: true
    centre_samples: true           # plus one sample per instance at its footprint's middle, approached straight down: a ring's pads close on it whole
    max_approach_tilt_deg: 45.0
    friction: 0.5                  # conservative against the simulator's 0.8
    width_margin: 0.003            # [m] per side (the fingers open to the contact width + 2x this: objects up to 44 mm fit the 50 mm gripper)
    min_clearance: 0.002           # [m] per side
    table_clearance: 0.001         # [m] fingertips over the table: below the centre of the thinnest wire (r 1.5 mm), so the pads close on its equator, not above it (which squeezes it out)
    approach_distance: 0.05        # [m]
    contact_band: 0.003            # [m]
    side_view_angle_deg: 60.0      # nearer face-on, a contact on a surface's rim takes its hidden side along the view ray
    pad_bins: 5
    min_points: 3
    collision_voxel: 0.003         # [m]
    nms_distance: 0.03             # [m]
    nms_angle_deg: 30.0
    min_score: 0.05
    max_proposals: 300
  suction:
    method: seal                   # seal (paper / Dex-Net 3.0) | normal_std (baseline)
    ring_samples: 16
    b: 500.0                       # [1/m]: sigma = 1 mm gives exp(-0.5) = 0.61
    ring_search_radius: 0.004      # [m] ~0.7x the cloud spacing
    ring_max_depth: 0.004          # [m] a rim point farther from the ring plane leaks (the bellows lip reaches 4 mm: robot control.suction.seal_gap_m)
    ring_max_warp: 0.0005          # [m] a rim bent out of plane by more than this leaks (robot control.suction.flatness_m): the side of a can or lying bottle (r 17-24 mm bends a 10 mm rim 1-1.5 mm)
    ring_max_bump: 0.0015          # [m] a rim point farther than this from the fitted plane is a ridge under the lip (a 3 mm wire across a box): it leaks; 3x the sensor's 0.5 mm noise
    interior_ring: true
    edge_margin: 0.003             # [m] a proposal's cup must also fit with this margin: a ring 3 mm wider than the cup lies on the face too (a lip at a can top's edge loses its seal as the object sways on the lift)
    cup_axis: rim                  # rim: the cup along the fitted rim plane's normal (a point normal from ~10 neighbours errs 1.7 deg on average, up to 6 deg, and a cup tilted on a flat top peels it off as it lifts); normal: the point normal (the paper's M1)
    normal_std_b: 5.0              # [1/rad]
    threshold: 0.3                 # the paper's u
    max_candidates: 3000
    cup_clearance: 0.002           # [m]
    approach_distance: 0.05        # [m]
    nms_distance: 0.01             # [m]
    nms_angle_deg: 30.0
    max_proposals: 300
    max_lever: 0.025               # [m] suctions farther from the object's centroid are dropped (a 0.4 kg book peels off a 10 mm cup held 15 N beyond ~3 cm, less while it accelerates); 0: keep all
  push:
    center: null                   # [m] null: the table centre
    protect_distance: 0.02         # [m]
    height: 0.004                  # [m] lowest tool point above the table (below the top of a lying pen) ...
    min_height: 0.0015             # [m] ... or half the object's observed height down to this (a 3 mm wire clip: ridden over at 4 mm)
    # Near the reach limit an arm reaches farther out a centimetre or two over the table than at it
    # (a lying bottle's push starts 3 mm beyond the suction arm at 10 mm planned at 20 mm): a push out
    # of reach at the push height is tried (proposed, and planned again) with the tool's lowest point
    # at half the object's observed height, up to this, when that is 4 mm or more higher (0: never).
    raise_height: 0.02             # [m]
    stroke_step: 0.02              # [m]
    max_stroke: 0.30               # [m]
    overshoot: 0.03                # [m]
    direction_offsets_deg: [0.0, -20.0, 20.0, -40.0, 40.0]
    band_directions: true
    tilts_deg: [0.0, 30.0]
    tilt_leans: [shoulder, stroke]  # a tilted tool's top toward the shoulder (reach), else its tip ahead along the push (the housing trails)
    path_clearance: 0.005          # [m]
    plough_factor: 0.3             # score factor of a push that shoves neighbours along (0: such pushes are never proposed)
    max_setback: 0.06              # [m] a tool start on a neighbour moves back behind it (in 1 cm steps), at most this far: the push shoves that neighbour along (scored by plough_factor; 0: never)
    table_margin: 0.02             # [m]
    top_k_reach: 3
  labels:                          # dense training labels from the meshes (perception/labels.py)
    grasp_samples_per_object: 300
    grasp_approaches: 12           # about each antipodal axis (those tilted over max_approach_tilt_deg are dropped)
    grasp_offsets: [0.0, 0.01]     # [m] TCP back from the contacts' midpoint along the approach
    suction_spacing: 0.002         # [m]
    scene_spacing: 0.003           # [m]
    label_radius: 0.005            # [m]
  draw_top_k: 15
# --- end proposals ---

# --- mission ---
mission:
  approach_distance: 0.06          # [m] straight approach onto the grasp / suction pose
  ik_time_budget_ms: 150.0         # [ms] IK time ceiling of the mission's plans (planning.ik.time_budget_ms if larger); rarely reached:
  ik_max_starts: 32                # [-] IK starts per pose in the mission's plans: ~25 ms on an idle 2-core machine, and the same result on a busy one
  max_revivals: 2                  # times a given-up object is taken up again once nothing else is left (the scene changed around it); once for one given up after failed attempts
  lift_height: 0.10                # [m]
  lift_to_carry_height: true       # the lift goes on up to the carry's height (the release height, 0.20 m, or higher) when that line is free: one motion, not a lift, a stop and a climb
  # Selection plans the shortest lift (0.6 x lift_height, the robot, the table and the bins only) from
  # each candidate's planned pose and passes over one the arm cannot lift from (IK cannot follow the
  # line near its reach, or the line runs the arm into itself). Forty seeds at 2485f0d: 8 of 60 failed
  # attempts were such lifts, found only once the tool had engaged.
  lift_check: true
  carry_speed: {grasp: 0.7, suction: 0.5}   # fractions of the acceleration and jerk limits while holding an object (lift, to the bin)
  carry_velocity: {grasp: 1.0, suction: 1.0} # fractions of the velocity limits then: the held object feels the accelerations (inertia, and the turn's v^2/r), not the cruise (cruising at 0.7 / 0.5 too took 0.3 s more per carry)
  # A grasp whose pads hold the object by less than depth_m along the approach (the object's part
  # between the pads, down to the fingertips: a wire clip lying flat, 2-4 mm) carries at these
  # fractions instead. Such a wire sits at the pads' lower edge and creeps along them under the
  # carry's accelerations until the edge squeezes it out (forty 14-object seeds at 975225a: 15 of 25
  # clip grasps dropped on the way; with this rule 6 of 35 shallow grasps failed).
  shallow_grip: {depth_m: 0.006, speed: 0.25, velocity: 0.25}
  carry_max_tilt_deg: 35.0         # [deg] a joint path to the bin keeps the tool within this of pointing down (or of its tilt after the lift): a swing flings a held object
  carry_via_x: 0.30                # [m] a straight line to the bin that passes too near the body: out along y at x >= this first, then in to the bin
  push_speed: 0.5                  # fraction of the joint limits for push strokes
  gripper_preopen_margin: 0.003    # [m] fingers open this much wider than the proposal (which has the collision-tested margins), up to the 50 mm maximum: slack for perception error
  suction_standoff: 0.002          # [m] the cup stops this far short of the perceived surface (the lip reaches the rest)
  height_preference: 1.0           # ranking x (1 + this x top height / 10 cm): the top of a pile first
  centre_sigma: 0.015              # [m] ranking favours tool poses near the object's centre (wrench resistance)
  max_unsealed_suctions: 1         # suctions on an object in which no vacuum built at all (the cup where it should be), then no more suction on it (a porous or woven top; over 120 missions every such suction was on a porous object, and the second one failed too)
  max_failed_attempts_per_object: 2
  max_unmapped_candidates: 3       # then this many the reachability map calls out of reach (exact IK decides)
  max_candidates: 8                # prehensile proposals tried with IK + plan per selection (best first)
  max_push_candidates: 4
  max_pushes_per_object: 2         # the paper's protocol
  held_radius: 0.10               # [m] the held object's collision box: its points this close to the tool (0.06 left a 17 cm bottle's ends, a basket's far wall out of it: carried into the body or a bin wall)
  bin_lid: true                    # an approach starting over the arm's bin is planned with a lid over the bin, below the arm's lowest point by the collision padding, one octree leaf and 3 mm: it leaves the bin before it goes down (the camera does not see the pile of what was dropped there, which reaches up to the tool)
  # The camera does not see into the bins either: with bin_piles, approaches, pushes and retracts
  # that do not start over a bin are planned around a block filling it up to where what was delivered
  # there may reach (Mission.pile_top). Off: forty seeds at f933299 with it on, 5 missions differed,
  # SR 0.909 -> 0.908, CR 0.943 -> 0.941 (README, eighteenth session); seed 8 at 5e35a2e on another
  # machine had a retract home sweep a book out of its bin, which it avoids.
  bin_piles: false
  push_start_solutions: 3          # IK solutions of a push's start tried until the stroke can be followed
  push_approach: 0.05              # [m]
  push_retreat: 0.06               # [m]
  push_min_motion: 0.04            # [m] a stroke the arm cannot follow to its end (IK loses the line, or it runs into something) is cut where it is still free, if the object still moves this far (0: never)
  retreat_height: 0.08             # [m]
  track_radius: 0.04               # [m]
  release_opening: 0.015          # [m] the gripper's release opens this much wider than the object (not all the way: the next approach opens the fingers on the way)
  # Once a carry to the bin has left the camera's view of the table for good (what is left of it, the
  # release over the bin included), it goes on in the background: the next cycle perceives, selects and
  # moves the other arm meanwhile (a motion that would meet the carrying arm waits for it to finish).
  # Off by default: forty seeds gained 3 % of time per pick, the bench lost SR (README, twelfth session).
  place_overlap: false
  # Both arms at work: a carry to the bin goes on in the background from its start (when its end is out
  # of the camera's view), and the next cycle goes on at once. It takes up the latest capture less what
  # was taken away when two depth frames, the carrying arm's pixels (its links and its held object's
  # box) left out, show nothing else changed; the instances the arm hides are not picked from it, and
  # no push or give-up is decided on it. The other arm may pick meanwhile (a motion that would meet the
  # carry waits for it). Otherwise the cycle waits until the carry has left the view and captures.
  pick_overlap: false
  busy_arm_rank: 0.3               # with pick_overlap, candidates of the arm whose carry goes on rank this much lower (its pick starts only after the carry)
  # Likewise an arm going home before a perception (after a push, a failed attempt, or a release whose
  # arm shows in the view): once the rest of its way keeps out of the view, the cycle perceives,
  # selects and moves the other arm meanwhile.
  retract_overlap: true
  release_wait_s: 0.3              # [s] after a release over the bin that arm stays still this long (the object falls clear); the next cycle perceives meanwhile
  engage_timeout_s: 2.5            # [s]
  pictures: true
  # Perceive waits until the scene is still: two ideal depth frames this far apart differ by more than
  # settle_depth_change in at most settle_max_pixels pixels (at most settle_max_frames frames).
  settle_interval_s: 0.15          # [s]
  settle_depth_change: 0.003       # [m]
  settle_max_pixels: 30
  settle_max_frames: 8
  # A still scene that differs from the latest capture's only where whole instances were taken away (the
  # table shows there now) goes on with that capture, less those instances' points and proposals:
  # no new capture, segmentation or proposals (perception/scene_change.py). Anything else moved: capture.
  carry_over: true
  carry_over_fraction: 0.9         # of an instance's points whose pixels changed and show the table: it was taken away
  carry_over_radius: 0.01          # [m] every other changed pixel lies this close (xy) to a taken-away instance's point
  carry_over_moved_fraction: 0.03  # an instance with more changed points than this (and than 2) moved: capture anew
  attempt_budgets: [[14, 19], [17, 22], [20, 25]]   # the paper's Table IV protocol
  extra_attempts: 5                # other object counts: N + 5
# --- end mission ---

# --- network ---
# The learned PGS scorer (perception/pgsnet). Paper settings where the paper gives them: 16,384 input
# points, Adam, batch 8, segmentation lr 1e-4 for 30k iterations. The paper's prehensile lr 0.02 is 10x
# Adam's usual scale; in our small check (benchmarks/pgsnet_lr_check.py, tiny model, synthetic scenes) it
# did not diverge but ended with a higher validation loss than 0.002 (11.2 vs 10.4), so we start at 0.002
# and divide by 10 on plateau as the paper does. Recheck on the real data set.
network:
  bins:
    center_range_m: 0.04           # [m] grasp-centre offset from its point, per axis, in [-0.04, 0.04]
    center_bins: 8                 # 1 cm bins
    width_range_m: [0.0, 0.05]     # [m] the SmartGripper's 50 mm opening
    width_bins: 10                 # 5 mm bins
    theta1_bins: 12                # azimuth [0, 2 pi): 30 deg bins
    theta2_bins: 6                 # elevation [0, pi/2]: 15 deg bins
    theta3_bins: 12                # in-plane rotation [-pi, pi): 30 deg bins
    grasp_symmetric: true          # fold grasp targets to theta3 in [-pi/2, pi/2)
  prehensile:
    num_points: 16384
    # GPR's / PointRCNN's sampling (4096, 1024, 256, 64 centroids; 16 + 32 neighbours) with narrower MLPs:
    # 0.63 M parameters (2.5 MB of float32 weights)
    sa_npoints: [4096, 1024, 256, 64]
    sa_radii_m: [[0.01, 0.02], [0.02, 0.04], [0.04, 0.08], [0.08, 0.16]]
    sa_nsamples: [[16, 32], [16, 32], [16, 32], [16, 32]]
    sa_mlps:
      - [[16, 16, 32], [16, 16, 32]]
      - [[32, 32, 64], [32, 48, 64]]
      - [[64, 64, 128], [64, 96, 128]]
      - [[128, 128, 256], [128, 128, 256]]
    fp_mlps: [[64, 64], [128, 128], [128, 128], [256, 256]]
    head_channels: 64
    height_scale_m: 0.1            # [m]
    fps: bucket_kdline             # fpsample's fastest variant here
    fps_kdline_height: 7
  segmentation:
    input_stride: 4                # 1032 x 772 -> 258 x 193 -> padded to 272 x 208
    channels: [16, 32, 64, 128, 128]
    groups: 4
    esp_branches: 4
    bottleneck_dilation: 2
    num_classes: 3                 # background, table, object
    xyz_scale_m: 0.25              # [m]
  meanshift: {bandwidth_m: 0.02, kernel: gaussian, max_iters: 10, num_seeds: 100, min_instance_pixels: 20}
  loss:
    focal_alpha: 0.25              # Lin et al.
    focal_gamma: 2.0
    grasp_focal: 1.0
    grasp_bins: 1.0
    grasp_score: 1.0
    suction_focal: 1.0
    suction_bins: 1.0
    suction_score: 1.0
    lambda_fg: 1.0
    lambda_co: 10.0
    huber_delta_m: 0.01            # [m]
  train_prehensile:
    {lr: 0.002, lr_decay: 0.1, plateau_patience: 3, min_lr: 1.0e-6, weight_decay: 0.0, batch_size: 8,
     iterations: 20000, val_fraction: 0.1, checkpoint_every: 500, num_workers: 2, augment: true}
  train_segmentation:
    {lr: 0.0001, lr_decay: 0.1, plateau_patience: 3, min_lr: 1.0e-7, weight_decay: 0.0, batch_size: 8,
     iterations: 30000, val_fraction: 0.1, checkpoint_every: 1000, num_workers: 2, augment: false}
  # proposals: positivity >= threshold (focal-loss probabilities run low: RetinaNet's 0.05), ranked by
  # positivity x predicted quality, greedy pose NMS (1 cm, 30 deg), at most max_* kept
  inference:
    {grasp_threshold: 0.05, suction_threshold: 0.05, max_grasps: 100, max_suctions: 100,
     nms_distance_m: 0.01, nms_angle_rad: 0.5236, num_threads: 1, collision_check: true, collision_pool: 3,
     seal_check: true}
  # collision_check: the executive's learned grasps pass the analytic grasps' whole-hand test on the
  # observed cloud (GraspNet-baseline's model-free collision detector); on the 18 test scenes most of
  # the network's top-50 grasps had a finger in a surface (benchmarks/results/pgsnet_eval.txt).
  # seal_check: its suctions pass the analytic seal test (a complete, flat ring under the cup); learned
  # missions, seeds 1-10: suctions that held 42 of 86 -> 42 of 59, CR 0.800 -> 0.864
  # (benchmarks/results/clearing_learned)
  # num_threads 1: on the shared 2-core machine 2 torch threads ran 0.3 s idle but 3-5 s under a load of
  # 4 (threads spinning against each other), 1 thread 0.5-0.7 s (benchmarks/pgsnet_inference.py)
  device: cpu                      # cpu | cuda
  # `pgs dataset`: random settled library scenes (robot.scene), noisy captures, dense labels from the
  # meshes (perception/labels.py); test split by a hash of each scene's seed
  dataset: {objects: [6, 14], test_fraction: 0.15, noise: true, suction_wrench: true}
  # `pgs eval`: predicted grasps / suctions checked on the scene meshes (perception/pgsnet/ground_truth.py)
  eval: {sample_spacing_m: 0.002, contact_band_m: 0.002, wrench: true, top_k: 50}
# --- end network ---
