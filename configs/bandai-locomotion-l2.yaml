# VARIANT (not shipped): the fixed-variance L2 L_info, lambda 0.1. Out dir: build/models/bandai-l2.
# It was the first shipped candidate (models/bandai-locomotion): the training split of
# ../shared/data/bandai2 (take-level, 80 % of every content x style group by name hash, see
# data::split_takes); 10 % of those takes (by name hash) validate. Style labels are never read.
data:
  kind: bvh
  dir: ../../shared/data/bandai2
  test_fraction: 0.2
  val_takes_fraction: 0.1
model:
  hidden: 256
  behavior_hidden: 128
  latent: 32
  history: 30            # 1 s at 30 fps
  window: 10
  horizon: 30
  demo_length: 60
  demo_min: 30
train:
  steps: 4000
  batch: 32
  lr: 0.001
  lr_decay: cosine
  lr_final: 0.05
  clip: 1.0
  lambda_info: 0.1
  beta_kl: 0.001
  validate_every: 100
  validation_samples: 256
  seed: 1
  threads: 1
  max_minutes: 45
  log_every: 20
  checkpoint_every: 200
  checkpoint_dir: ../build/checkpoints/bandai-locomotion
