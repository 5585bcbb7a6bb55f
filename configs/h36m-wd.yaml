# An experiment for #15, not shipped: the shipped H3.6M recipe (h36m.yaml) with AdamW weight
# decay 0.05, for 12,000 steps: the longer run without decay overfit from step 6,800 on
# (configs/README). S11 validation chooses; S5 is never seen. Paths relative to this file.
data:
  kind: h36m
  dir: ../../shared/data/h36m
  subjects: [1, 6, 7, 8, 9, 11]
  actions: []            # empty: all 15
  leak_free: true
  val_subjects: [11]
  val_fraction: 0.2
model:
  hidden: 256
  behavior_hidden: 128
  latent: 32
  history: 50            # 2 s at 25 fps
  window: 10             # m
  horizon: 25            # 1 s; rolled out as 3 windows, loss on the first 25 frames
  demo_length: 50        # L
  demo_min: 25
train:
  steps: 12000
  batch: 32
  lr: 0.001
  lr_decay: cosine
  lr_final: 0.05
  clip: 1.0
  weight_decay: 0.05
  lambda_info: 0.1
  beta_kl: 0.001
  validate_every: 100
  validation_samples: 256
  seed: 1
  threads: 1
  max_minutes: 170
  log_every: 20
  checkpoint_every: 200
  checkpoint_dir: ../build/checkpoints/h36m-wd
