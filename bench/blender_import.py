"""Blender's time to import a matpoint run and to change frames (the add-on's handler reads the frame
from particles.h5 and updates the vertices and attributes), without and with the sphere instances:

    blender -b --factory-startup --python tools/blender/matpoint_blender.py --python bench/blender_import.py -- out/default

Prints the particle count, the import's seconds and the milliseconds per frame change (every frame
of the cache once, in order, evaluated as a render would).
"""
import sys
import time

import bpy

run = sys.argv[sys.argv.index("--") + 1]
for spheres in (False, True):
    for o in list(bpy.data.objects):  # a clean scene (the startup cube, the first pass's import)
        bpy.data.objects.remove(o)
    start = time.perf_counter()
    bpy.ops.matpoint.import_cache(directory=run, spheres=spheres, surfaces=False)
    imported = time.perf_counter() - start
    scene = bpy.context.scene
    obj = bpy.data.objects["matpoint particles"]
    frames = scene.frame_end - scene.frame_start + 1
    start = time.perf_counter()
    for f in range(scene.frame_start, scene.frame_end + 1):
        scene.frame_set(f)
        obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
    per_frame = (time.perf_counter() - start) / frames
    print("matpoint import: %d particles, %d frames, spheres %s: import %.2f s, %.1f ms per frame change" % (
        len(obj.data.vertices), frames, "on" if spheres else "off", imported, 1e3 * per_frame))
