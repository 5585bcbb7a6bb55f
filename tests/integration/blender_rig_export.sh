# Sourced by blender_rig_check.sh and blender_rig_stream.sh, with bin, data, src and work set:
# exits 77 (skip) without Blender or the take, then has Blender 3.4 (Debian) re-export the
# Bandai-Namco take as its own rig (blender_export_rig.py: Blender's names, Z up, metres, 60 fps).
# Sets take (the original), rig (the re-export) and joint_map (a file mapping the two names
# Blender's convention shares with others: its hips bone is "spine").
command -v blender >/dev/null || { echo "SKIP: blender not installed (apt-get install blender)"; exit 77; }
take="$data/bandai2/dataset-2_walk_normal_001.bvh"
[ -f "$take" ] || { echo "SKIP: $take absent"; exit 77; }
mkdir -p "$work"
rig="$work/blender_rig.bvh"
timeout 300 blender -b --factory-startup --python "$src/tests/integration/blender_export_rig.py" -- "$take" "$rig" 60 \
  >"$work/blender_rig.log" 2>&1 || { tail -20 "$work/blender_rig.log"; echo "FAIL: Blender's export"; exit 1; }
joint_map="$work/blender_rig_map.yaml"
printf 'Hips: spine\nSpine: spine.001\njoint_Root: root\n' >"$joint_map"
