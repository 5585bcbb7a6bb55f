#!/usr/bin/env bash
# examples/python/subscribe.py against a live stylecast-sim + stylecast-node (--units m --up z --spread), all three
# started by `stylecast launch` (the example is the required process: when it has decoded
# its windows and exits 0, the launch stops the others and exits 0).
#   python_example_check.sh BIN_DIR SOURCE_DIR PYTHON_MODULES_DIR DATA_DIR
# Exit 77 (skipped) when a binary, a Python module, the model or the data is missing.
set -euo pipefail
bin=$1 src=$2 pydir=$3 data=${STYLECAST_DATA:-$4}
absolute() { case "$1" in /*) echo "$1" ;; *) echo "$PWD/$1" ;; esac; }
bin=$(absolute "$bin") src=$(absolute "$src") pydir=$(absolute "$pydir") data=$(absolute "$data")
windows=5

skip() { echo "SKIP: $*"; exit 77; }
for b in stylecast stylecast-sim stylecast-node; do
  [ -x "$bin/$b" ] || skip "$bin/$b not built"
done
/usr/bin/python3 -c 'import zmq, google.protobuf' 2>/dev/null || skip "python3-zmq or python3-protobuf missing"
[ -f "$pydir/stylecast/msgs/prediction_pb2.py" ] || skip "$pydir has no generated modules (target stylecast_msgs_python)"
[ -f "$src/models/bandai-locomotion/model.json" ] || skip "no model in $src/models/bandai-locomotion"
take="$data/bandai2/dataset-2_walk_normal_001.bvh"
[ -f "$take" ] || skip "motion data not found at $take; run scripts/fetch-data or set STYLECAST_DATA"

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat > "$work/example.yaml" <<EOF
processes:
  - name: sim
    exec: $bin/stylecast-sim
    args: [--bvh, "$take", --subject, walker, --loop, --pub, "\${endpoint:sim}", --quiet]
  - name: node
    exec: $bin/stylecast-node
    args: [--sub, "\${endpoint:sim}", --pub, "\${endpoint:node}", --model, "$src/models/bandai-locomotion", --units, m, --up, z, --spread, --quiet]
  - name: py
    exec: /usr/bin/python3
    args: ["$src/examples/python/subscribe.py", "\${endpoint:node}", --count, "$windows", --duration, "40", --joint, "1"]
    env: {PYTHONPATH: "$pydir"}
EOF
set +e
"$bin/stylecast" launch "$work/example.yaml" --duration 60 >"$work/out.txt" 2>"$work/err.txt"
code=$?
set -e
cat "$work/out.txt"
cat "$work/err.txt" >&2
[ "$code" -eq 0 ] || { echo "FAIL: stylecast launch exited with $code"; exit 1; }
got=$(grep -c '^\[py\] window walker first_frame [0-9]* m [0-9]* latency' "$work/out.txt" || true)
[ "$got" -ge "$windows" ] || { echo "FAIL: the example decoded $got windows, expected $windows"; exit 1; }
# The node was asked for metres with Z up (as ROS wants): Python's protobuf reads that, and the
# hips' predicted path is at a person's hip height above the floor.
/usr/bin/python3 - "$work/out.txt" <<'PY'
import re, sys
rows = [l for l in open(sys.argv[1]) if l.startswith("[py] window walker")]
for l in rows:
    m = re.search(r"root \(([-0-9.]+), ([-0-9.]+), ([-0-9.]+)\) m, z up", l)
    if not m:
        sys.exit(f"FAIL: no root trajectory in metres with z up in: {l.strip()}")
    if not 0.6 < float(m.group(3)) < 1.2:
        sys.exit(f"FAIL: the hips at {m.group(3)} m above the floor: {l.strip()}")
    # --spread: sigma of the hips (--joint 1) in metres, a few mm to a few dm, growing over the window.
    m = re.search(r"sigma ([0-9.]+)\.\.([0-9.]+)", l)
    if not m or not 0.001 < float(m.group(1)) <= float(m.group(2)) < 0.5:
        sys.exit(f"FAIL: no sigma of 1 mm to 0.5 m, growing, in: {l.strip()}")
print(f"OK: {len(rows)} windows in metres, Z up, the hips 0.6-1.2 m high, with a spread")
PY
echo "OK: the example decoded $got windows"
