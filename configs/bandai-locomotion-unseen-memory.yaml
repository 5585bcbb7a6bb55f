# Issue 14's "demonstration as memory" ablation: configs/bandai-locomotion-unseen.yaml (elderly
# and feminine held out of training) with a demonstration memory: at each step the decoder also
# reads the velocities that followed the demonstration's 10-frame sub-sequences most like the
# context's last 10 frames (64-wide learned query and key maps; model.memory_keys and
# model.memory_source, docs/MODEL.md), so that an unseen style can be followed without being
# stored in the weights. Sizes fixed before the run, never tuned on the held-out styles. Runs in
# libtorch (train, eval, predict), not yet in the node. Original header:
# The unseen-styles model (models/bandai-locomotion-unseen): as bandai-locomotion.yaml, with the
# styles elderly and feminine held out of training entirely (every content), so that
# `stylecast eval style` can measure one-shot imitation of styles the generator never saw.
# Why these two: each has a clear signature (elderly: slow, bent, short steps; feminine: hip
# sway, narrow gait and arm carriage) and they are unlike each other, so imitating them is not
# explained by one nearby seen style. Original header:
# The shipped Bandai-Namco locomotion model (models/bandai-locomotion): the training split of
# ../shared/data/bandai2 (take-level, 80 % of every content x style group by name hash, see
# data::split_takes); 10 % of those takes (by name hash) validate. Style labels are never read.
#
# Local motion (docs/MODEL.md): frame-invariant inputs, so the node's encoder advances one
# GRU step per frame. 128 units: a fresh 10-frame window per subject per frame for 200+
# subjects on two cores (issue 5). Cross-style terms: contrastive L_info and L_style.
data:
  kind: bvh
  dir: ../../shared/data/bandai2
  test_fraction: 0.2
  val_takes_fraction: 0.1
  exclude_styles: [elderly, feminine]
model:
  hidden: 128
  behavior_hidden: 128
  latent: 32
  history: 30            # 1 s at 30 fps: the shortest history the encoder is trained on
  window: 10
  horizon: 30
  demo_length: 60
  demo_min: 30
  local_motion: true
  memory_keys: 64        # the memory's query / key width
  memory_query: 10       # M: frames of a query and a key
  memory_source: demo    # keys from the demonstration b is inferred from
train:
  steps: 2800
  batch: 32
  lr: 0.002
  lr_decay: cosine
  lr_final: 0.05
  clip: 1.0
  lambda_info: 0.1
  info_loss: contrastive
  lambda_style: 0.5
  history_max: 60        # histories of 1-2 s: the node's encoder runs on without a reset
  beta_kl: 0.001
  validate_every: 100
  validation_samples: 256
  seed: 1
  threads: 1
  max_minutes: 45
  log_every: 20
  checkpoint_every: 200
  checkpoint_dir: ../build/checkpoints/bandai-locomotion-unseen-memory
