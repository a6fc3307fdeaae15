"""Perception: what the overhead depth sensor sees and what the robot can do with it.

Depth image -> organized XYZ image -> world point cloud (16,384 points); instance segmentation; the
per-point grasp and suction proposals and the push proposals (analytic, or the learned PGS network)
behind one ``Scorer`` interface.
"""
