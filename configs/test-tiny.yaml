# A tiny configuration for tests and smoke runs: two H3.6M takes, a small network, seconds.
data:
  kind: h36m
  dir: ../../shared/data/h36m
  subjects: [1]
  actions: [walking]
  val_subjects: [1]
  val_fraction: 0.3
model:
  hidden: 32
  behavior_hidden: 16
  latent: 8
  history: 10
  window: 5
  horizon: 10
  demo_length: 10
  demo_min: 6
train:
  steps: 20
  batch: 8
  lr: 0.003
  lambda_info: 0.1
  validate_every: 10
  validation_samples: 16
  seed: 1
  threads: 1
  log_every: 5
  checkpoint_every: 10
