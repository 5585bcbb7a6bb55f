#!/usr/bin/env bash
# Outside judge: Blender 3.4 (Debian) imports BVH files written by `stylecast bvh convert`,
# and the world positions of its pose bones match `stylecast bvh positions` (our FK).
# Usage: blender_bvh_check.sh BIN_DIR DATA_DIR WORK_DIR. Exit 77 (skip) without Blender or data.
set -euo pipefail
bin=$1 data=$2 work=$3
command -v blender >/dev/null || { echo "SKIP: blender not installed (apt-get install blender)"; exit 77; }
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$work"
cases=()
bandai="$data/bandai2/dataset-2_walk-turn-left_elderly_001.bvh"
[ -f "$bandai" ] && cases+=("bandai:$bandai")
h36m="$data/h36m/S5/walking_1.txt"
[ -f "$h36m" ] && cases+=("h36m:$h36m")
[ "${#cases[@]}" -gt 0 ] || { echo "SKIP: no motion data under $data"; exit 77; }

for c in "${cases[@]}"; do
  name=${c%%:*} src=${c#*:}
  out="$work/blender_$name.bvh"
  "$bin/stylecast" bvh convert "$src" "$out" >/dev/null
  "$bin/stylecast" bvh positions "$out" --frames 0:300:25 --json > "$work/blender_$name.json"
  # Tolerance: 1e-3 of the file's unit (cm for Bandai-Namco, mm for H3.6M): Blender works in
  # float32; measured 3.7e-4 cm (Bandai-Namco) and 2.2e-4 mm (H3.6M) on this data.
  log="$work/blender_$name.log"
  if timeout 300 blender -b --factory-startup --python "$here/blender_bvh_check.py" -- \
       "$out" "$work/blender_$name.json" 0.001 >"$log" 2>&1; then
    grep '^blender:' "$log"
  else
    grep -E '^blender:|Error|Traceback' "$log" || tail -20 "$log"
    echo "FAIL: $name ($src)"
    exit 1
  fi
done
echo "PASS: ${#cases[@]} files match Blender's pose bones"
