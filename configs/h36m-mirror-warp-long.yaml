# Issue 15: the shipped recipe (configs/h36m-mirror-warp.yaml) for 24,000 steps instead of 16,000:
# with the mirror and speed augmentations its validation was still falling at the end of 16,000
# steps. One process, one thread, beside other work; max_minutes keeps it inside 90 minutes.
# All 15 actions, the six training subjects, leak-free (files byte-identical to S5 test files dropped). Validation: the last 20 % of
# every S11 take (held out of training); S5 is never seen. Paths relative to this file.
# Key reference: configs/README.md.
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
  steps: 24000
  batch: 32
  lr: 0.001
  lr_decay: cosine
  lr_final: 0.05
  clip: 1.0
  lambda_info: 0.1
  beta_kl: 0.001
  augment_mirror: 0.5
  augment_time_warp: 0.1
  validate_every: 100
  validation_samples: 256
  seed: 1
  threads: 1
  max_minutes: 88
  log_every: 20
  checkpoint_every: 200
  checkpoint_dir: ../build/checkpoints/h36m-mirror-warp-long
