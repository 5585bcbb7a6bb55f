#!/usr/bin/env bash
# Outside judge of retargeting: Blender 3.4 (Debian) re-exports a Bandai-Namco take as another
# rig (its own BVH exporter: Blender's rig names thigh.L/shin.L/..., Z up, metres, all joints
# with position channels, 60 fps), and `stylecast eval bvh` on that file, retargeted onto the
# model's skeleton and resampled to its 30 fps, scores within 15 % of the original file at every
# horizon (issue 17; measured: equal).
# Without the joint map for the two names Blender's convention shares with others (its hips
# bone is "spine"), the file is refused naming what is missing.
# Usage: blender_rig_check.sh BIN_DIR DATA_DIR SOURCE_DIR WORK_DIR. Exit 77 (skip) without Blender or data.
set -euo pipefail
bin=$1 data=$2 src=$3 work=$4
# shellcheck source=blender_rig_export.sh
. "$src/tests/integration/blender_rig_export.sh"
model="$src/models/bandai-locomotion"
grep '^blender:' "$work/blender_rig.log"

"$bin/stylecast" eval bvh "$take" --model "$model" --windows all -q --json "$work/original.json" >/dev/null
"$bin/stylecast" eval bvh "$rig" --model "$model" --windows all --up z --units m \
  --joint-map "$joint_map" --json "$work/rig.json" >"$work/rig.out" 2>&1 || { cat "$work/rig.out"; exit 1; }
grep -q "UpperLeg_L <- thigh.L" "$work/rig.out" || { cat "$work/rig.out"; echo "FAIL: no joint map printed"; exit 1; }
grep -q "60 fps resampled to the model's 30 fps" "$work/rig.out" || { cat "$work/rig.out"; echo "FAIL: not resampled"; exit 1; }
set +e
"$bin/stylecast" eval bvh "$rig" --model "$model" --up z --units m >"$work/refused.out" 2>&1
code=$?
set -e
[ "$code" -eq 1 ] && grep -q "'Hips' has no source" "$work/refused.out" ||
  { cat "$work/refused.out"; echo "FAIL: not refused with the missing joint named (exit $code)"; exit 1; }

/usr/bin/python3 - "$work/original.json" "$work/rig.json" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
worst = 0.0
for ms, x in a["methods"][0]["mpjpe_mm"].items():
    y = b["methods"][0]["mpjpe_mm"][ms]
    worst = max(worst, abs(y - x) / x)
    print(f"blender rig: {ms} ms: MPJPE {y:.1f} mm through Blender's export, {x:.1f} mm on the original")
if worst > 0.15:
    sys.exit(f"FAIL: {100 * worst:.1f} % apart (more than 15 %)")
print(f"PASS: within {100 * worst:.2f} % at every horizon")
PY
