# The demo's simulator scenario (launch/demo.yaml runs stylecast-sim --scenario on an expanded
# copy of this file: ${data} is the data root). Format: docs/scenario.md.
#
# Two subjects replay Bandai-Namco walking takes of the test split (data::split_takes, 20 % of
# every content x style group by file-name hash: the model never trained on them), looped:
#  - walker: a normal walk; every 5 s the style request switches to a 2 s demonstration of
#    another style (elderly, active, exhausted, feminine, masculine, youthful, normal), taken
#    from other test takes. The node then predicts the same walk "in" that style, so the
#    scorer's error shows how much the style conditioning moves the prediction.
#  - strider: an elderly walk with a demonstration of the same style (another elderly test
#    take) from the start: the matched-style case.
# The cycle runs twice (14 switches, 70 s); the last style then stays. (stylecast-sim notes
# once per demonstration that its actor's bone offsets differ: expected, the Bandai-Namco actors differ.)
subjects:
  walker:
    bvh: ${data}/bandai2/dataset-2_walk_normal_006.bvh
    loop: true
  strider:
    bvh: ${data}/bandai2/dataset-2_walk_elderly_008.bvh
    loop: true
events:
  - {at: 0.0, subject: strider, style_demo: {bvh: ${data}/bandai2/dataset-2_walk_elderly_011.bvh, from: 30, to: 90, name: elderly}}
  - {at: 0.0, subject: walker, style_demo: {bvh: ${data}/bandai2/dataset-2_walk_elderly_003.bvh, from: 30, to: 90, name: elderly}}
  - {at: 5.0, subject: walker, style_demo: {bvh: ${data}/bandai2/dataset-2_walk_active_011.bvh, from: 30, to: 90, name: active}}
  - {at: 10.0, subject: walker, style_demo: {bvh: ${data}/bandai2/dataset-2_walk_exhausted_016.bvh, from: 30, to: 90, name: exhausted}}
  - {at: 15.0, subject: walker, style_demo: {bvh: ${data}/bandai2/dataset-2_walk_feminine_020.bvh, from: 30, to: 90, name: feminine}}
  - {at: 20.0, subject: walker, style_demo: {bvh: ${data}/bandai2/dataset-2_walk_masculine_017.bvh, from: 30, to: 90, name: masculine}}
  - {at: 25.0, subject: walker, style_demo: {bvh: ${data}/bandai2/dataset-2_walk_youthful_017.bvh, from: 30, to: 90, name: youthful}}
  - {at: 30.0, subject: walker, style_demo: {bvh: ${data}/bandai2/dataset-2_walk_normal_008.bvh, from: 30, to: 90, name: normal}}
  - {at: 35.0, subject: walker, style_demo: {bvh: ${data}/bandai2/dataset-2_walk_elderly_003.bvh, from: 30, to: 90, name: elderly}}
  - {at: 40.0, subject: walker, style_demo: {bvh: ${data}/bandai2/dataset-2_walk_active_011.bvh, from: 30, to: 90, name: active}}
  - {at: 45.0, subject: walker, style_demo: {bvh: ${data}/bandai2/dataset-2_walk_exhausted_016.bvh, from: 30, to: 90, name: exhausted}}
  - {at: 50.0, subject: walker, style_demo: {bvh: ${data}/bandai2/dataset-2_walk_feminine_020.bvh, from: 30, to: 90, name: feminine}}
  - {at: 55.0, subject: walker, style_demo: {bvh: ${data}/bandai2/dataset-2_walk_masculine_017.bvh, from: 30, to: 90, name: masculine}}
  - {at: 60.0, subject: walker, style_demo: {bvh: ${data}/bandai2/dataset-2_walk_youthful_017.bvh, from: 30, to: 90, name: youthful}}
  - {at: 65.0, subject: walker, style_demo: {bvh: ${data}/bandai2/dataset-2_walk_normal_008.bvh, from: 30, to: 90, name: normal}}
