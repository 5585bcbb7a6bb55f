"""Outside judge: Blender's own BVH importer reads a file we wrote, and the world positions
of its pose bones must match our forward kinematics.

Run: blender -b --factory-startup --python blender_bvh_check.py -- FILE.bvh EXPECTED.json TOL
EXPECTED.json is `stylecast bvh positions FILE --json` output: {"joints": [...],
"frames": [{"index": f, "positions": [[x, y, z], ...]}, ...]} in the file's units, Y-up.
"""
import builtins
import json
import sys

# Blender 3.4's importer opens files with mode 'rU', which Python 3.11 rejects.
_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    return _open(file, mode.replace("U", ""), *args, **kwargs)


builtins.open = _open_without_u

import bpy  # noqa: E402
from mathutils import Vector  # noqa: E402


def main():
    argv = sys.argv[sys.argv.index("--") + 1:]
    bvh_path, expected_path, tol = argv[0], argv[1], float(argv[2])
    with _open(expected_path) as f:
        expected = json.load(f)
    # axis_up='Y', axis_forward='-Z' (the defaults) turn BVH Y-up into Blender Z-up:
    # blender (x, y, z) = bvh (x, -z, y). Scale 1 keeps the file's units.
    bpy.ops.import_anim.bvh(filepath=bvh_path, global_scale=1.0, rotate_mode="NATIVE",
                            update_scene_fps=False, update_scene_duration=True,
                            use_fps_scale=False, frame_start=1)
    arm = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
    worst = 0.0
    worst_at = None
    checked = 0
    for frame in expected["frames"]:
        bpy.context.scene.frame_set(frame["index"] + 1)
        for name, p in zip(expected["joints"], frame["positions"]):
            bone = arm.pose.bones.get(name)
            if bone is None:
                print(f"blender: no pose bone named {name}")
                return 2
            head = arm.matrix_world @ bone.head
            ours = Vector((p[0], -p[2], p[1]))
            err = (head - ours).length
            checked += 1
            if err > worst:
                worst, worst_at = err, (frame["index"], name)
    print(f"blender: {checked} joint positions compared, max error {worst:.6f} at {worst_at}")
    wanted = len(expected["frames"]) * len(expected["joints"])
    if checked == 0 or checked != wanted:
        print(f"blender: compared {checked} joint positions, expected {wanted}: nothing to judge")
        return 3
    return 0 if worst <= tol else 1


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    import os
    os._exit(code)
