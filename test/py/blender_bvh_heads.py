"""Run inside Blender: imports a BVH with Blender's own importer and writes every
bone's head position on every frame, back in the BVH's axes (Y up) and in metres.

    blender -b --factory-startup --python test/py/blender_bvh_heads.py -- IN.bvh SCALE OUT.json

SCALE is Blender's global_scale (0.01 for a centimetre BVH). Used by test_bvh_blender.py."""
import builtins
import json
import sys

import bpy
import io_anim_bvh.import_bvh as import_bvh

# Debian's Blender 3.4 runs its importer on Python 3.11, where open(..., 'rU') is an
# error; the module looks `open` up in its globals first.
import_bvh.open = lambda f, mode="r", *a, **k: builtins.open(f, mode.replace("U", ""), *a, **k)

argv = sys.argv[sys.argv.index("--") + 1:]
path, scale, out = argv[0], float(argv[1]), argv[2]
bpy.ops.wm.read_factory_settings(use_empty=True)
# QUATERNION: with NATIVE, Blender re-expresses each rotation as a bone-space Euler in float, which at
# a gimbal lock (an elbow bent to 90 degrees) turns a bone by 0.8 degrees (world/README.md, "Demo world v2").
bpy.ops.import_anim.bvh(filepath=path, global_scale=scale, frame_start=1, use_fps_scale=False,
                        update_scene_fps=True, update_scene_duration=True, rotate_mode="QUATERNION",
                        axis_forward="-Z", axis_up="Y")
arm = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
scene = bpy.context.scene
names = [b.name for b in arm.pose.bones]
frames = []
with open(path) as fh:
    n_frames = int(next(line for line in fh if line.startswith("Frames:")).split()[1])
for f in range(1, n_frames + 1):
    scene.frame_set(f)
    row = []
    for b in arm.pose.bones:
        h = arm.matrix_world @ b.head
        row.append([h.x, h.z, -h.y])  # Blender Z up, -Y forward -> BVH Y up, +Z forward
    frames.append(row)
with open(out, "w") as fh:
    json.dump({"names": names, "fps": scene.render.fps, "frames": frames}, fh)
