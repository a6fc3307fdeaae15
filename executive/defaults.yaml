# PGS shipped defaults. Override any subset with `pgs ... --config FILE`; `pgs config show` prints the
# effective settings. Units: m, rad, s, kg, N (deg only where a key says so).

robot:
  backend: mujoco                  # mujoco | kinematic
  tools: {left: suction, right: gripper}   # gripper | suction per arm
  suction_cup_radius: 0.010        # [m]
  suction_hold_force: 8.0          # [N] vacuum hold force at a perfect seal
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
    bin_size: [0.16, 0.16, 0.05]

sim:
  timestep: 0.002                  # [s]
  control_rate_hz: 250.0           # [Hz]

planning:
  ik: {solver: placo, time_budget_ms: 5.0, tol_position: 0.0001, tol_rotation: 0.001}
  planner: {name: RRTConnect, time_budget_s: 1.0, simplify_time_s: 0.05, resolution: 0.02}

limits: {velocity_scale: 1.0, acceleration_scale: 1.0, jerk_scale: 1.0}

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
     nms_distance_m: 0.01, nms_angle_rad: 0.5236, num_threads: 1}
  # num_threads 1: on the shared 2-core machine 2 torch threads ran 0.3 s idle but 3-5 s under a load of
  # 4 (threads spinning against each other), 1 thread 0.5-0.7 s (benchmarks/pgsnet_inference.py)
  device: cpu                      # cpu | cuda
# --- end network ---
