"""The learned PGS scorer (the paper's network), on plain arrays.

Data flow::

    world cloud (N x 3) --pointnet2.build_plan (FPS + ball query + 3-NN, numpy)--> SamplingPlan
        --prehensile.PrehensileNet (PointNet++ MSG backbone, grasp + suction heads)--> per-point logits
        --prehensile.decode_* + bins--> grasp (T_world_tcp, width, score) / suction (T_world_tcp, score)
    world XYZ image (H x W x 3) --unet.SegmentationUNet--> foreground logits + 3-D centre offsets
        --meanshift.cluster_centres--> instance map -> instances (id, centroid, cloud point indices)

Modules, one concept each: ``bins`` (bin + residual coding, pose <-> angle parameters), ``losses``,
``pointnet2`` (sampling, grouping, set abstraction, feature propagation), ``prehensile`` (the two-head
model and its decoding), ``unet`` (ESP modules, the U-Net), ``meanshift``, ``metrics`` (GraspNet /
SuctionNet AP, UOIS overlap P/R/F), ``dataset`` (the on-disk sample format), ``train`` (training
loops), ``scorer`` (``LearnedScorer``, ``load_models``), ``synthetic`` (box/cylinder scenes with
analytic targets, for tests and benchmarks).
"""
