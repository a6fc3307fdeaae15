# Fine-tuning the shipped prehensile weights' suction head alone on the rebuilt data set
# (pgs train prehensile --init shipped --only suction_head); backbone and grasp head kept.
network:
  prehensile:
    sa_npoints: [2048, 512, 128, 32]
  train_prehensile:
    {lr: 0.001, lr_decay: 0.3, plateau_patience: 4, min_lr: 1.0e-6, weight_decay: 0.0, batch_size: 4,
     iterations: 600, val_fraction: 0.1, checkpoint_every: 25, num_workers: 1, augment: true}
