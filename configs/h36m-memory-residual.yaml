# Issue 15's memory-residual ablation: configs/h36m-memory.yaml (mirror p 0.5, speed 0.9-1.1,
# a history memory over 10-frame sub-sequences with 64-wide keys) plus the memory's direct path
# to the output (model.memory_residual): each step's velocity is the head's output plus a
# learned per-dimension gate (starting at 0) times the attended velocity, as History Repeats
# Itself adds its attended motion to its output. Everything else, sizes included, as
# h36m-memory.yaml, fixed before the run. All 15 actions, the six training subjects, leak-free.
# Validation: the last 20 % of every S11 take (held out of training); S5 is never seen. Paths
# relative to this file. Key reference: configs/README.md.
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
  memory_keys: 64        # the history memory's query / key width
  memory_query: 10       # M: frames of a query and a key
  memory_residual: true  # the attended velocity, gated, added to the output
train:
  steps: 16000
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
  max_minutes: 70
  log_every: 20
  checkpoint_every: 200
  checkpoint_dir: ../build/checkpoints/h36m-memory-residual
