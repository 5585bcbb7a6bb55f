# The frame_l2 ablation of configs/h36m.yaml (not shipped; README, Accuracy): L_BC in the
# Euler metric's form (each frame's raw angle error, one norm), 11,000 steps on two threads in
# at most 58 minutes. All 15 actions, the six training subjects, leak-free. Validation: the last 20 % of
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
  steps: 11000
  batch: 32
  lr: 0.001
  lr_decay: cosine
  lr_final: 0.05
  clip: 1.0
  lambda_info: 0.1
  bc_loss: frame_l2       # the Euler metric's form: each frame's raw angle error, one norm
  beta_kl: 0.001
  validate_every: 250
  validation_samples: 256
  seed: 1
  threads: 2
  max_minutes: 58
  log_every: 20
  checkpoint_every: 500
  checkpoint_dir: ../build/checkpoints/h36m-frame-l2
