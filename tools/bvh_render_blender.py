"""Run inside Blender: imports a BVH with Blender's importer, evaluates its pose on one
frame and renders it headless with Workbench, from the camera of the CLI's filmstrip
(yaw 35 deg, pitch 14 deg, 4.2 m, 38 deg vertical field of view, looking at the mean
root over +-10 frames at the body's mean height). Each bone is drawn as a capsule
between the heads Blender computed (armatures themselves do not render).

    blender -b --factory-startup --python tools/bvh_render_blender.py -- IN.bvh FRAME OUT.png [W H]

FRAME counts from 0 (BVH frame 0 = Blender frame 1). Used by tools/bvh_figure.py."""
import builtins
import math
import sys

import bpy
import io_anim_bvh.import_bvh as import_bvh
from mathutils import Vector

# Debian's Blender 3.4 on Python 3.11: the importer's open(..., 'rU') is an error there.
import_bvh.open = lambda f, mode="r", *a, **k: builtins.open(f, mode.replace("U", ""), *a, **k)

argv = sys.argv[sys.argv.index("--") + 1:]
path, frame, out = argv[0], int(argv[1]), argv[2]
W, H = (int(argv[3]), int(argv[4])) if len(argv) > 4 else (240, 320)
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_anim.bvh(filepath=path, frame_start=1, use_fps_scale=False, axis_forward="-Z", axis_up="Y")
arm = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
scene = bpy.context.scene


def heads(f):
    scene.frame_set(f + 1)
    return {b.name: arm.matrix_world @ b.head for b in arm.pose.bones}


with open(path) as fh:
    n_frames = int(next(line for line in fh if line.startswith("Frames:")).split()[1])
# Camera target as the filmstrip's: mean root ground position over +-10 frames, mean joint height.
window = [heads(f) for f in range(max(0, frame - 10), min(n_frames - 1, frame + 10) + 1)]
tx = sum(h["pelvis"].x for h in window) / len(window)
ty = sum(h["pelvis"].y for h in window) / len(window)
tz = sum(sum(v.z for v in h.values()) / len(h) for h in window) / len(window)
pose = heads(frame)
root = pose["pelvis"]
d = math.hypot(tx - root.x, ty - root.y)
if d > 0.5:
    tx, ty = root.x + (tx - root.x) * 0.5 / d, root.y + (ty - root.y) * 0.5 / d
target = Vector((tx, ty, tz))

colors = {"left": (0.149, 0.408, 0.839, 1), "right": (0.839, 0.22, 0.173, 1), "centre": (0.204, 0.212, 0.251, 1)}
mats = {}
for side, c in colors.items():
    m = bpy.data.materials.new(side)
    m.diffuse_color = c
    mats[side] = m


def side_of(name):
    return "left" if name.startswith("left") else "right" if name.startswith("right") else "centre"


def capsule(a, b, r, mat):
    v = b - a
    bpy.ops.mesh.primitive_cylinder_add(radius=r, depth=v.length, location=(a + b) / 2, vertices=16)
    cyl = bpy.context.object
    cyl.rotation_mode = "QUATERNION"
    cyl.rotation_quaternion = Vector((0, 0, 1)).rotation_difference(v)
    cyl.data.materials.append(mat)
    for p in (a, b):
        bpy.ops.mesh.primitive_uv_sphere_add(radius=r, location=p, segments=16, ring_count=8)
        bpy.context.object.data.materials.append(mat)


for b in arm.pose.bones:
    if b.parent is not None:
        capsule(pose[b.parent.name], pose[b.name], 0.025, mats[side_of(b.name)])
bpy.ops.mesh.primitive_uv_sphere_add(radius=0.1, location=pose["head"] + Vector((0, 0, 0.06)))
bpy.context.object.data.materials.append(mats["centre"])
bpy.ops.mesh.primitive_plane_add(size=6, location=(target.x, target.y, 0))
floor = bpy.data.materials.new("floor")
floor.diffuse_color = (0.88, 0.88, 0.86, 1)
bpy.context.object.data.materials.append(floor)

# Camera: the filmstrip's yaw/pitch in BVH axes (Y up), converted to Blender's (Z up): (x, y, z) -> (x, -z, y).
yaw, pitch, dist = math.radians(35), math.radians(14), 4.2
eye_bvh = (target.x + dist * math.sin(yaw) * math.cos(pitch), tz + dist * math.sin(pitch),
           -target.y + dist * math.cos(yaw) * math.cos(pitch))
eye = Vector((eye_bvh[0], -eye_bvh[2], eye_bvh[1]))
cam_data = bpy.data.cameras.new("cam")
cam_data.sensor_fit = "VERTICAL"
cam_data.angle = math.radians(38)
cam = bpy.data.objects.new("cam", cam_data)
scene.collection.objects.link(cam)
cam.location = eye
cam.rotation_mode = "QUATERNION"
cam.rotation_quaternion = (target - eye).to_track_quat("-Z", "Y")
scene.camera = cam

scene.render.engine = "BLENDER_WORKBENCH"
scene.display.shading.light = "STUDIO"
scene.display.shading.color_type = "MATERIAL"
scene.display.shading.show_shadows = True
scene.render.resolution_x, scene.render.resolution_y = W, H
scene.render.resolution_percentage = 100
scene.render.film_transparent = False
scene.world = bpy.data.worlds.new("w")
scene.world.color = (0.965, 0.961, 0.941)
scene.render.filepath = out
scene.render.image_settings.file_format = "PNG"
bpy.ops.render.render(write_still=True)
