# A validation model for issue 14, not shipped: as configs/bandai-locomotion-unseen.yaml, but
# with exhausted and youthful held out instead of elderly and feminine. Test-time adaptation
# settings are tuned on its held-out styles (`stylecast eval style --split train
# --unseen-styles exhausted,youthful`: training-split takes, which no model of this project
# was selected on), never on elderly or feminine and never on test takes; then they are
# applied unchanged to models/bandai-locomotion-unseen on the test takes. The pair was chosen
# before any run to resemble the test pair: one slow, bent style (exhausted ~ elderly) and one
# light, expressive one (youthful ~ feminine). This model trains on elderly and feminine
# training takes; it is only ever measured on exhausted and youthful. Original header:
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
  exclude_styles: [exhausted, youthful]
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
  checkpoint_dir: ../build/checkpoints/bandai-locomotion-valstyles
