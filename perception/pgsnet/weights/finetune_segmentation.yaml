# Fine-tuning the segmentation U-Net (the first shipped weights) on the data set grown to 315 scenes
# (pgs train segmentation --init shipped); the prehensile model is not touched. The run was stopped
# at step 1147 (37 epochs; the validation loss flat at 0.139-0.141 from step ~800, lr decayed to
# 8e-6) and finished with `--iterations 1147`, which writes the model from that checkpoint
# (MODEL_CARD.md has the commands).
network:
  train_segmentation:
    {lr: 0.0003, lr_decay: 0.3, plateau_patience: 3, min_lr: 1.0e-6, weight_decay: 0.0, batch_size: 8,
     iterations: 2000, val_fraction: 0.1, checkpoint_every: 100, num_workers: 1, augment: false}
