"""The `blur16` view in Blender Cycles, for BENCHMARKS.md: the tool users would otherwise reach for.

Run:  blender -b -P scripts/blender_bench.py -- [--frames N] [--samples 16] [--out DIR]

Builds the comparable scene from swarmcam's own glTF assets (ground, walls, home plate, the
cubes of the default arena within 3 m of the first rover, without their tag textures, which
swarmcam draws at run time), the real camera (320 x 240, the calibration's focal length and
principal point, 0.195 m up, pitched 25.88 deg down, at the first rover's start pose), a sun at
45 deg from azimuth 135 deg and a sky, then renders N frames with Cycles on the CPU at 16
samples with motion blur (the rover driving 0.2 m/s and turning 60 deg/s, shutter open half a
frame), and prints the seconds a frame after one warm-up frame.
"""

import math
import os
import subprocess
import sys
import time
import tomllib

import bpy
import numpy

# Debian's Blender 3.4 glTF importer still uses numpy.bool, which numpy 1.24 removed.
if not hasattr(numpy, "bool"):
    numpy.bool = bool

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ASSETS = os.path.join(ROOT, "assets")


def args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    opts = {"--frames": "5", "--samples": "16", "--out": ""}
    for k, v in zip(argv[::2], argv[1::2]):
        opts[k] = v
    return int(opts["--frames"]), int(opts["--samples"]), opts["--out"]


def import_model(name):
    before = set(bpy.data.objects)
    bpy.ops.import_scene.gltf(filepath=os.path.join(ASSETS, f"{name}.gltf"))
    objs = [o for o in bpy.data.objects if o not in before]
    meshes = [o for o in objs if o.type == "MESH"]
    for o in meshes:
        o.rotation_mode = "XYZ"  # the importer leaves quaternions, which rotation_euler ignores
    return meshes


def main():
    frames, samples, out = args()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.use_denoising = False
    scene.render.resolution_x = 320
    scene.render.resolution_y = 240
    scene.render.resolution_percentage = 100
    scene.render.use_motion_blur = True
    scene.render.motion_blur_shutter = 0.5
    scene.render.fps = 30

    # The default arena from swarmcam itself.
    swarmcam = os.path.join(ROOT, "target", "release", "swarmcam")
    default = tomllib.loads(subprocess.run([swarmcam, "scene", "--print-default"],
                                           capture_output=True, text=True, check=True).stdout)
    x0, y0, heading0 = 1.308, 0.0, math.pi
    # swarmcam's assets are z-up; Blender's importer takes glTF as y-up and turns them onto
    # their side: X by -90 deg turns them back (applied before the rest of each transform).
    upright = -math.pi / 2
    for name in ("ground", "home_plate"):
        for o in import_model(name):
            o.rotation_euler = (upright, 0, 0)
    size = default["arena"]["size_m"]
    thickness, wall_height = 0.05, default["arena"].get("wall_height_m", 0.33)
    wall = import_model("wall")[0]
    for k in range(4):
        # The unit wall scaled to the arena side, its height and thickness (local axes after
        # the import's turn: x, then the model's z as y, its y as z).
        a = k * math.pi / 2
        w = wall.copy()
        bpy.context.collection.objects.link(w)
        w.scale = (size + 2 * thickness, wall_height, thickness)
        w.location = (-(size / 2 + thickness / 2) * math.sin(a), (size / 2 + thickness / 2) * math.cos(a), 0)
        w.rotation_euler = (upright, 0, a)
    bpy.data.objects.remove(wall)
    cube = import_model("cube")[0]
    near = [c["position_m"] for c in default["cube"]
            if math.hypot(c["position_m"][0] - x0, c["position_m"][1] - y0) < 3.0]
    for p in near:
        c = cube.copy()
        bpy.context.collection.objects.link(c)
        c.location = (p[0], p[1], 0.0)
        c.rotation_euler = (upright, 0, 0)
    bpy.data.objects.remove(cube)

    # Sun at 45 deg elevation from azimuth 135 deg, and a sky.
    sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    bpy.context.collection.objects.link(sun)
    sun.data.energy = 5.0
    sun.rotation_euler = (math.radians(45), 0, math.radians(135 + 90))
    world = bpy.data.worlds.new("sky")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs[0].default_value = (0.5, 0.6, 0.8, 1.0)
    scene.world = world

    # The real camera.
    fx, cx, cy, width = 376.711141, 159.282944, 119.710353, 320.0
    cam = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    bpy.context.collection.objects.link(cam)
    scene.camera = cam
    cam.data.sensor_fit = "HORIZONTAL"
    cam.data.sensor_width = 3.6
    cam.data.lens = fx * cam.data.sensor_width / width
    cam.data.shift_x = (width / 2 - cx) / width
    cam.data.shift_y = (cy - 120.0) / width
    forward, left, height, pitch = 0.12, -0.03, 0.195, math.radians(25.878621815661326)
    speed, turn = 0.2, math.radians(60.0)
    for f in range(1, frames + 3):
        t = (f - 1) / scene.render.fps
        h = heading0 + turn * t
        x = x0 + speed / turn * (math.sin(h) - math.sin(heading0))
        y = y0 + speed / turn * (math.cos(heading0) - math.cos(h))
        cam.location = (x + forward * math.cos(h) - left * math.sin(h),
                        y + forward * math.sin(h) + left * math.cos(h), height)
        cam.rotation_euler = (math.pi / 2 - pitch, 0, h - math.pi / 2)
        cam.keyframe_insert("location", frame=f)
        cam.keyframe_insert("rotation_euler", frame=f)

    times = []
    for f in range(1, frames + 2):
        scene.frame_set(f)
        if out:
            scene.render.filepath = os.path.join(out, f"blender_{f:03d}.png")
        t = time.perf_counter()
        bpy.ops.render.render(write_still=bool(out))
        if f > 1:
            times.append(time.perf_counter() - t)
    times.sort()
    print(f"blender cycles: {len(near)} cubes, {samples} samples, motion blur, 320x240: "
          f"median {times[len(times) // 2]:.3f} s a frame over {len(times)} frames "
          f"({', '.join(f'{x:.2f}' for x in times)})")


main()
