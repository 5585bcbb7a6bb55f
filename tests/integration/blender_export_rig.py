"""Outside judge: Blender re-exports one of our takes as another rig would: its importer reads
the BVH in metres (scale 0.01) into Blender's Z-up world, the bones are renamed to Blender's
own rig convention (thigh.L, shin.L, upper_arm.L, ...), and Blender's BVH exporter writes the
file (Z up, metres, its own offsets and channel orders).

Run: blender -b --factory-startup --python blender_export_rig.py -- IN.bvh OUT.bvh [FPS]
With FPS (60), the scene runs at that rate, the take's keys are spread over it (the importer's
fps scaling) and the exporter writes every scene frame, Blender's interpolation in between.
"""
import builtins
import sys

# Blender 3.4's importer opens files with mode 'rU', which Python 3.11 rejects.
_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    return _open(file, mode.replace("U", ""), *args, **kwargs)


builtins.open = _open_without_u

import bpy  # noqa: E402

# Bandai-Namco's names -> Blender's rig names (Rigify's metarig: spine, thigh.L, ...).
NAMES = {
    "joint_Root": "root", "Hips": "spine", "Spine": "spine.001", "Chest": "chest", "Neck": "neck",
    "Head": "head", "Shoulder_L": "shoulder.L", "UpperArm_L": "upper_arm.L", "LowerArm_L": "forearm.L",
    "Hand_L": "hand.L", "Shoulder_R": "shoulder.R", "UpperArm_R": "upper_arm.R", "LowerArm_R": "forearm.R",
    "Hand_R": "hand.R", "UpperLeg_L": "thigh.L", "LowerLeg_L": "shin.L", "Foot_L": "foot.L", "Toes_L": "toe.L",
    "UpperLeg_R": "thigh.R", "LowerLeg_R": "shin.R", "Foot_R": "foot.R", "Toes_R": "toe.R",
}


def main():
    argv = sys.argv[sys.argv.index("--") + 1:]
    src, dst = argv[0], argv[1]
    fps = int(argv[2]) if len(argv) > 2 else 0
    if fps:
        bpy.context.scene.render.fps = fps
        bpy.context.scene.render.fps_base = 1.0
    bpy.ops.import_anim.bvh(filepath=src, global_scale=0.01, rotate_mode="NATIVE", update_scene_fps=not fps,
                            update_scene_duration=True, use_fps_scale=bool(fps), frame_start=1)
    arm = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
    for bone in arm.data.bones:
        bone.name = NAMES.get(bone.name, bone.name)
    bpy.context.view_layer.objects.active = arm
    arm.select_set(True)
    scene = bpy.context.scene
    bpy.ops.export_anim.bvh(filepath=dst, frame_start=scene.frame_start, frame_end=scene.frame_end,
                            global_scale=1.0, rotate_mode="NATIVE", root_transform_only=False)
    print(f"blender: exported {dst}: {len(arm.data.bones)} bones, frames {scene.frame_start}-{scene.frame_end}, "
          f"{scene.render.fps} fps")


main()
