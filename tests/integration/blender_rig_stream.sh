#!/usr/bin/env bash
# Outside judge of live retargeting and resampling (issue 17): Blender 3.4 (Debian) re-exports a
# Bandai-Namco take as another rig (its BVH exporter: Blender's rig names, Z up, metres, 60 fps),
# and the simulator streams it, and the original take beside it, into one node. The node maps the
# rig onto the model's skeleton, resamples its 60 fps to the model's 30 and publishes its windows
# back on the rig's skeleton at 60 fps; `stylecast topic score` scores both subjects against what
# they really did next. The rig's MPJPE is within 15 % of the original's at every horizon.
# Usage: blender_rig_stream.sh BIN_DIR DATA_DIR SOURCE_DIR WORK_DIR. Exit 77 (skip) without Blender or data.
set -euo pipefail
bin=$1 data=$2 src=$3 work=$4
# shellcheck source=blender_rig_export.sh
. "$src/tests/integration/blender_rig_export.sh"
rm -f "$work"/*.ep

pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; }
trap cleanup EXIT
wait_ep() {  # wait_ep FILE: its endpoint, within 30 s
  for _ in $(seq 300); do [ -s "$1" ] && { cat "$1"; return; }; sleep 0.1; done
  echo "FAIL: no endpoint in $1" >&2; exit 1
}
"$bin/stylecast-sim" --bvh "$take" --subject original --loop --pub 'tcp://127.0.0.1:*' \
  --endpoint-file "$work/original.ep" -q >"$work/sim-original.log" 2>&1 &
pids+=($!)
"$bin/stylecast-sim" --bvh "$rig" --subject rig --up z --units m --loop --pub 'tcp://127.0.0.1:*' \
  --endpoint-file "$work/rig.ep" -q >"$work/sim-rig.log" 2>&1 &
pids+=($!)
original=$(wait_ep "$work/original.ep")
rig_ep=$(wait_ep "$work/rig.ep")
# Horizon 12 (400 ms at 30 fps): every window reaches 333 ms at 60 fps too, whatever the phase of
# its newest frame against the model's frames.
"$bin/stylecast-node" --model "$src/models/bandai-locomotion" --sub "$original" "$rig_ep" --joint-map "$joint_map" \
  --horizon 12 --stride 2 --pub 'tcp://127.0.0.1:*' --endpoint-file "$work/node.ep" --adapt-steps 0 >"$work/node.log" 2>&1 &
pids+=($!)
node=$(wait_ep "$work/node.ep")
timeout 60 "$bin/stylecast" topic score --sub "$original" "$rig_ep" "$node" --duration 20 --json -q >"$work/score.jsonl"
grep -q "60 fps resampled to the model's 30 fps" "$work/node.log" || { cat "$work/node.log"; echo "FAIL: not resampled"; exit 1; }
grep -q "UpperLeg_L <- thigh.L" "$work/node.log" || { cat "$work/node.log"; echo "FAIL: no joint map printed"; exit 1; }

/usr/bin/python3 - "$work/score.jsonl" <<'PY'
import json, sys
totals = {}
for line in open(sys.argv[1]):
    r = json.loads(line)
    if r.get("record") == "total":
        totals[r["subject"]] = r
if set(totals) != {"original", "rig"}:
    sys.exit(f"FAIL: scores for {sorted(totals)}, not for original and rig")
worst = 0.0
for ho, hr in zip(totals["original"]["horizons"], totals["rig"]["horizons"]):
    assert ho["horizon_ms"] == hr["horizon_ms"]
    if min(ho["samples"], hr["samples"]) < 100:
        sys.exit(f"FAIL: {ho['horizon_ms']} ms: {ho['samples']} and {hr['samples']} samples (fewer than 100)")
    x, y = ho["model_mm"], hr["model_mm"]
    worst = max(worst, abs(y - x) / x)
    print(f"streamed rig: {ho['horizon_ms']:g} ms: MPJPE {y:.1f} mm through Blender's export at 60 fps "
          f"({hr['samples']} samples), {x:.1f} mm on the original at 30 fps; zero-velocity {hr['zero_velocity_mm']:.1f} and {ho['zero_velocity_mm']:.1f} mm")
    if y >= hr["zero_velocity_mm"]:
        sys.exit(f"FAIL: {ho['horizon_ms']} ms: the rig's windows do not beat zero-velocity")
if worst > 0.15:
    sys.exit(f"FAIL: {100 * worst:.1f} % apart (more than 15 %)")
print(f"PASS: within {100 * worst:.2f} % at every horizon")
PY
