# The settings the shipped PGS weights were trained with (`pgs train ... --config` this file; see
# MODEL_CARD.md beside it). Everything else is the shipped defaults (executive/defaults.yaml).
# Chosen for a CPU-only budget of about half an hour per model on a shared 2-core machine:
# - prehensile: half the paper's / GPR's sampling (2,048, 512, 128, 64 -> 32 centroids) on the
#   same 16,384-point input: a training step costs a quarter (4,096 first-level centroids with
#   48 neighbours each dominated it), inference about half;
# - segmentation: the default U-Net, but lr 1e-3 (the synthetic check's) for a few hundred steps
#   instead of the paper's 1e-4 for 30,000.
# Both models were trained at once, one torch thread each (OMP_NUM_THREADS=1), on the shared 2-core
# machine: ~2-5 s per prehensile step of 4 scenes and ~3-5 s per segmentation step of 8 scenes (the
# other developers' load varied). The shipped weights were trained in resumed stages (MODEL_CARD.md):
# prehensile to 400 steps, then resumed to 640; segmentation to 400, then resumed to 540 (the
# iterations below are the final counts; a resumed run ends its epoch at the stop, a single run does
# not, so one uninterrupted run is not bit-identical). About 40 minutes of wall time for both.
network:
  prehensile:
    sa_npoints: [2048, 512, 128, 32]
  train_prehensile:
    {lr: 0.002, lr_decay: 0.1, plateau_patience: 2, min_lr: 1.0e-6, weight_decay: 0.0, batch_size: 4,
     iterations: 640, val_fraction: 0.1, checkpoint_every: 25, num_workers: 1, augment: true}
  train_segmentation:
    {lr: 0.001, lr_decay: 0.1, plateau_patience: 2, min_lr: 1.0e-6, weight_decay: 0.0, batch_size: 8,
     iterations: 540, val_fraction: 0.1, checkpoint_every: 50, num_workers: 1, augment: false}
