# Three easy objects, one per tool: a cube either tool can pick, a wide flat box only the suction cup
# can pick (wider than the 50 mm gripper), and a narrow dowel only the gripper can pick.
objects:
  - {name: cube, shape: box, size: [0.035, 0.035, 0.035], mass: 0.08, pose: {xyz: [0.33, -0.12, 0.0175], rpy: [0, 0, 0.3]}}
  - {name: flat_box, shape: box, size: [0.09, 0.07, 0.025], mass: 0.12, pose: {xyz: [0.32, 0.18, 0.0125], rpy: [0, 0, -0.2]}}
  - {name: dowel, shape: cylinder, size: [0.009, 0.08], mass: 0.03, pose: {xyz: [0.40, -0.28, 0.009], rpy: [1.5708, 0, 0.4]}}
settle: true
