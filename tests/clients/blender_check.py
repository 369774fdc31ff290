"""Run inside Blender by tests/clients/test_clients.py:

    blender -b --factory-startup --python-exit-code 1 --python tools/blender/matpoint_blender.py \
            --python tests/clients/blender_check.py -- RUN

Imports RUN with bpy.ops.matpoint.import_cache (spheres on), steps the timeline and checks, at two
frames, the vertex count and the attribute values against particles.h5 read with h5py; the
sphere instances (Geometry Nodes) carry the attributes; the surface sequences follow the frames.
Prints one line "MATPOINT_CHECK {json}" with what it measured; any failed check raises (exit 1).
"""
import json
import os
import sys
import time

import bpy
import h5py
import mathutils
import numpy as np

run = sys.argv[sys.argv.index("--") + 1]
h5 = os.path.join(run, "particles.h5")
with h5py.File(h5, "r") as f:
    frames = sorted(f["frames"].keys())
    reference = {int(k): {n: f["frames"][k][n][()] for n in ("position", "velocity", "J", "material", "body")} for k in frames}

# A clean scene (the factory startup's cube, camera and light removed).
for obj in list(bpy.data.objects):
    bpy.data.objects.remove(obj)
start = time.perf_counter()
result = bpy.ops.matpoint.import_cache(directory=run, frame_start=1, spheres=True, color_by="speed")
import_seconds = time.perf_counter() - start
assert result == {"FINISHED"}, result
scene = bpy.context.scene
particles = bpy.data.objects["matpoint particles"]
assert scene.frame_start == 1 and scene.frame_end == len(frames), (scene.frame_start, scene.frame_end)
# The cache's up (+y: the default scene's gravity is -y) is Blender's +Z, its x stays x.
world = particles.matrix_world.to_3x3()
assert (world @ mathutils.Vector((0, 1, 0)) - mathutils.Vector((0, 0, 1))).length < 1e-6, world
assert (world @ mathutils.Vector((1, 0, 0)) - mathutils.Vector((1, 0, 0))).length < 1e-6, world


def attribute(mesh, name, width):
    a = mesh.attributes[name]
    out = np.zeros(len(a.data) * width, dtype=np.float64 if a.data_type != "INT" else np.int64)
    a.data.foreach_get("vector" if width == 3 else "value", out)
    return out.reshape(-1, width) if width > 1 else out


def check_frame(k):
    """Blender frame 1 + k shows cache frame k: positions, velocity, speed, J, material, body."""
    scene.frame_set(1 + k)
    mesh = particles.data
    ref = reference[k]
    n = ref["position"].shape[0]
    assert len(mesh.vertices) == n, (len(mesh.vertices), n)
    co = np.zeros(3 * n)
    mesh.vertices.foreach_get("co", co)
    co = co.reshape(n, 3)
    dim = ref["position"].shape[1]
    assert np.allclose(co[:, :dim], ref["position"], atol=1e-6), k  # Blender stores float32
    v = attribute(mesh, "velocity", 3)
    assert np.allclose(v[:, :dim], ref["velocity"], atol=1e-5)
    assert np.allclose(attribute(mesh, "speed", 1), np.linalg.norm(ref["velocity"], axis=1), rtol=1e-5, atol=1e-6)
    assert np.allclose(attribute(mesh, "J", 1), ref["J"], rtol=1e-6)
    assert np.array_equal(attribute(mesh, "material", 1), ref["material"])
    assert np.array_equal(attribute(mesh, "body", 1), ref["body"])
    return co


last = len(frames) - 1
first_co = check_frame(0)
last_co = check_frame(last)
assert not np.allclose(first_co, last_co)  # it moved: the frames are not the same data
again = check_frame(0)  # back again: the handler reads frame 0 afresh
assert np.array_equal(again, first_co)

# The import time per frame (the handler's read and update), over every frame.
start = time.perf_counter()
for k in range(len(frames)):
    scene.frame_set(1 + k)
per_frame = (time.perf_counter() - start) / len(frames)

# Spheres: 12 vertices (an icosphere) per particle, realized, with the particles' attributes.
depsgraph = bpy.context.evaluated_depsgraph_get()
evaluated = particles.evaluated_get(depsgraph).to_mesh()
n = reference[last]["position"].shape[0]
assert len(evaluated.vertices) == 12 * n, (len(evaluated.vertices), n)
assert "speed" in evaluated.attributes and particles.data.materials[0].name.startswith("matpoint colour")
speeds = np.zeros(len(evaluated.vertices))
evaluated.attributes["speed"].data.foreach_get("value", speeds)
assert np.allclose(np.sort(np.unique(np.round(speeds, 5))), np.sort(np.unique(np.round(
    np.linalg.norm(reference[last]["velocity"], axis=1).astype(np.float32), 5))), atol=2e-5)
particles.evaluated_get(depsgraph).to_mesh_clear()

# Surfaces: the OBJ sequence swaps its mesh with the frame, the VDB sequence is a volume sequence.
surfaces = {o.name: o for o in bpy.data.objects if o.name.startswith("matpoint surface")}
obj_surface = surfaces.get("matpoint surface_obj")
vdb_surface = surfaces.get("matpoint surface_vdb")
assert obj_surface is not None and vdb_surface is not None, sorted(surfaces)
scene.frame_set(1)
mesh0 = obj_surface.data
faces0 = len(mesh0.polygons)
scene.frame_set(1 + last)
assert obj_surface.data != mesh0 and len(obj_surface.data.polygons) > 0 and faces0 > 0
# The surface in the cache's axes, as the particles: its vertices within the particles' box (+ 2 dx).
verts = np.zeros(3 * len(obj_surface.data.vertices))
obj_surface.data.vertices.foreach_get("co", verts)
verts = verts.reshape(-1, 3)
ref = reference[last]["position"]
assert np.all(verts.min(axis=0) > ref.min(axis=0) - 0.1) and np.all(verts.max(axis=0) < ref.max(axis=0) + 0.1)
assert obj_surface.rotation_quaternion == particles.rotation_quaternion
assert vdb_surface.type == "VOLUME" and vdb_surface.data.is_sequence
assert vdb_surface.data.frame_duration == last + 1, vdb_surface.data.frame_duration
for k in (0, last):  # Blender frame 1 + k reads the file of cache frame k
    scene.frame_set(1 + k)
    vdb_surface.data.grids.load()
    assert vdb_surface.data.grids.frame_filepath.endswith("frame_%06d.vdb" % k), vdb_surface.data.grids.frame_filepath
    assert "surface" in [g.name for g in vdb_surface.data.grids], [g.name for g in vdb_surface.data.grids]

print("MATPOINT_CHECK " + json.dumps({
    "particles": n, "frames": len(frames), "import_seconds": import_seconds, "seconds_per_frame": per_frame,
    "surface_faces": [faces0, len(obj_surface.data.polygons)], "blender": bpy.app.version_string}))
