"""matpoint caches in Blender: an animated point cloud with the particles' attributes, and the
exported surface sequences.

Install: Edit > Preferences > Add-ons > Install..., pick this file, enable "Import-Export: matpoint".
Or without installing:  blender -b --python tools/blender/matpoint_blender.py --python-expr \\
    "import bpy; bpy.ops.matpoint.import_cache(directory='out/default')"

File > Import > matpoint cache (particles.h5) runs bpy.ops.matpoint.import_cache(directory=DIR), which
- makes a mesh object of vertices, one per particle, whose positions and attributes (velocity,
  speed, J, material, body, and plastic where the cache has it) follow the timeline: Blender frame
  frame_start + k shows cache frame k (read from DIR/particles.h5 on each frame change);
- sets the scene's frame range and frame rate to the cache's (set_timeline);
- rotates the objects so that the cache's up (against gravity, +y in matpoint's scenes) is
  Blender's +Z (z_up; vertices and attributes stay in the cache's axes, in object space);
- optionally instances a sphere of the particle radius on every vertex (Geometry Nodes, `spheres`),
  with a ready material "matpoint colour" coloured by an attribute (`color_by`: speed, J, material...);
- imports the surfaces `matpoint export DIR --format vdb|obj --out DIR/SUB` wrote in any sub-folder
  of DIR: VDB files as a volume sequence, OBJ files as a mesh whose data is swapped on frame change.

The cache is read with h5py (Debian: apt-get install python3-h5py; Debian's Blender runs Debian's
Python, where it installs).
"""
import glob
import json
import os
import re

import bpy
import mathutils
from bpy.app.handlers import persistent
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

try:
    import h5py
    import numpy as np
except ImportError:  # said when an import is asked for
    h5py = None

bl_info = {
    "name": "matpoint",
    "author": "matpoint",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "File > Import > matpoint cache (particles.h5)",
    "description": "Imports matpoint particle caches as animated point clouds, and their surface sequences",
    "category": "Import-Export",
}

H5PY_MISSING = ("matpoint: h5py is missing in Blender's Python ({}): on Debian, apt-get install python3-h5py; "
                "elsewhere, `{} -m pip install h5py`")

# Per object: cache path -> what the frame handler needs (kept out of the .blend, rebuilt on load).
_FRAME_COUNTS = {}
_OBJ_MESHES = {}


def _h5py_error():
    import sys
    return H5PY_MISSING.format(sys.version.split()[0], sys.executable)


def cache_file(directory):
    path = bpy.path.abspath(directory)
    return path if path.endswith(".h5") else os.path.join(path, "particles.h5")


def _text(value):
    return value.decode() if isinstance(value, bytes) else str(value)


def read_header(path):
    """dim, frame count, frame times, dx, frame rate and names of a particles.h5."""
    with h5py.File(path, "r") as f:
        frames = sorted(f["frames"].keys())
        scene = json.loads(f.attrs["scene"]) if "scene" in f.attrs else {}
        return {
            "dim": int(f.attrs["dim"]),
            "frames": len(frames),
            "times": [float(f["frames"][k].attrs["time"]) for k in frames],
            "dx": float(f.attrs["dx"]),
            "frame_rate": float(scene.get("frame_rate", 30)),
            "gravity": [float(g) for g in scene.get("gravity", [])],
            "ppc": max([b.get("particles_per_cell", 8) for b in scene.get("bodies", [])] or [8]),
            "materials": [_text(m) for m in f.attrs.get("materials", [])],
            "bodies": [_text(b) for b in f.attrs.get("bodies", [])],
            "count": int(f["frames"][frames[0]]["id"].shape[0]),
        }


def read_frame(path, k):
    """Cache frame k: position and velocity as N x 3 (z = 0 in 2D), J, material, body, plastic."""
    with h5py.File(path, "r") as f:
        g = f["frames"]["%06d" % k]
        out = {name: g[name][()] for name in g.keys()}
    for name in ("position", "velocity"):
        a = out[name]
        if a.shape[1] == 2:
            a = np.concatenate([a, np.zeros((a.shape[0], 1))], axis=1)
        out[name] = np.ascontiguousarray(a, dtype=np.float32)
    return out


ATTRIBUTES = [("velocity", "FLOAT_VECTOR"), ("speed", "FLOAT"), ("J", "FLOAT"), ("material", "INT"), ("body", "INT"),
              ("plastic", "FLOAT")]


def set_frame_data(mesh, data):
    """Vertices and attributes of `mesh` from one cache frame (rows in id order: same vertex, same particle)."""
    n = data["position"].shape[0]
    if len(mesh.vertices) != n:
        mesh.clear_geometry()
        mesh.vertices.add(n)
    mesh.vertices.foreach_set("co", data["position"].ravel())
    values = {
        "velocity": data["velocity"].ravel(),
        "speed": np.linalg.norm(data["velocity"], axis=1).astype(np.float32),
        "J": data["J"].astype(np.float32),
        "material": data["material"].astype(np.int32),
        "body": data.get("body", data["material"]).astype(np.int32),
    }
    if "plastic" in data:
        values["plastic"] = data["plastic"].astype(np.float32)
    for name, kind in ATTRIBUTES:
        if name not in values:
            continue
        attr = mesh.attributes.get(name) or mesh.attributes.new(name, kind, "POINT")
        attr.data.foreach_set("vector" if kind == "FLOAT_VECTOR" else "value", values[name])
    mesh.update()


def cache_frame_for(obj, scene_frame):
    """The cache frame an object shows at a Blender frame: clamped to the cache's frames."""
    count = obj.get("matpoint_frames", 1)
    return min(max(scene_frame - obj.get("matpoint_frame_start", 0), 0), count - 1)


@persistent
def on_frame_change(scene, depsgraph=None):
    if h5py is None:
        return
    for obj in scene.objects:
        if "matpoint_cache" in obj and obj.type == "MESH":
            k = cache_frame_for(obj, scene.frame_current)
            if obj.get("matpoint_shown", -1) == k:
                continue
            path = obj["matpoint_cache"]
            if os.path.exists(path):
                set_frame_data(obj.data, read_frame(path, k))
                obj["matpoint_shown"] = k
        elif "matpoint_surface" in obj and obj.type == "MESH":
            show_surface_frame(obj, scene.frame_current)


# ---- surfaces ------------------------------------------------------------------------------------

FRAME_FILE = re.compile(r"frame_(\d+)\.(obj|vdb)$")


def surface_sequences(directory):
    """Sub-folders of a run folder with exported surfaces: (folder, 'obj' or 'vdb', {cache frame: file})."""
    found = []
    for sub in sorted(glob.glob(os.path.join(directory, "*"))):
        if not os.path.isdir(sub):
            continue
        for ext in ("vdb", "obj"):
            files = {}
            for path in glob.glob(os.path.join(sub, "frame_*." + ext)):
                m = FRAME_FILE.search(os.path.basename(path))
                if m:
                    files[int(m.group(1))] = path
            if files:
                found.append((sub, ext, files))
    return found


def load_obj_mesh(path, name):
    """One OBJ file's mesh data (Blender's OBJ importer), without the object it makes."""
    before = set(bpy.data.objects)
    # In the cache's own axes (no Y-up conversion): the object's rotation maps them, as for the particles.
    if hasattr(bpy.ops.wm, "obj_import"):
        bpy.ops.wm.obj_import(filepath=path, forward_axis="Y", up_axis="Z")
    else:
        bpy.ops.import_scene.obj(filepath=path, axis_forward="Y", axis_up="Z")
    made = [o for o in bpy.data.objects if o not in before]
    mesh = made[0].data if made else bpy.data.meshes.new(name)
    mesh.name = name
    for o in made:
        bpy.data.objects.remove(o)
    mesh.use_fake_user = False
    return mesh


def show_surface_frame(obj, scene_frame):
    files = json.loads(obj["matpoint_surface"])
    frames = sorted(int(k) for k in files)
    k = scene_frame - obj.get("matpoint_frame_start", 0)
    earlier = [f for f in frames if f <= k]
    f = earlier[-1] if earlier else frames[0]  # a strided export shows its last frame until the next
    if obj.get("matpoint_shown", -1) == f:
        return
    key = (obj.name, f)
    mesh = _OBJ_MESHES.get(key)
    if mesh is None or mesh.name not in bpy.data.meshes:
        mesh = load_obj_mesh(files[str(f)], "%s %06d" % (obj.name, f))
        _OBJ_MESHES[key] = mesh
    obj.data = mesh
    obj["matpoint_shown"] = f


def up_rotation(header):
    """The rotation that turns the cache's up (against gravity; +y without gravity, as the scenes
    are written) into Blender's +Z."""
    g = header["gravity"] + [0.0] * (3 - len(header["gravity"]))
    up = -mathutils.Vector(g[:3])
    if up.length == 0:
        up = mathutils.Vector((0.0, 1.0, 0.0))
    return up.normalized().rotation_difference(mathutils.Vector((0.0, 0.0, 1.0)))


def place(obj, rotation):
    if rotation is not None:
        obj.rotation_mode = "QUATERNION"
        obj.rotation_quaternion = rotation


def import_surfaces(context, directory, frame_start, collection, rotation):
    made = []
    for folder, ext, files in surface_sequences(directory):
        name = "matpoint " + os.path.basename(folder)
        first = min(files)
        if ext == "vdb":
            volume = bpy.data.volumes.new(name)
            volume.filepath = files[first]
            volume.is_sequence = True
            volume.frame_duration = max(files) - first + 1
            # Blender reads file number (scene frame - frame_start + 1 + frame_offset).
            volume.frame_start = frame_start + first
            volume.frame_offset = first - 1
            volume.sequence_mode = "CLIP"
            obj = bpy.data.objects.new(name, volume)
        else:
            obj = bpy.data.objects.new(name, bpy.data.meshes.new(name))
            obj["matpoint_surface"] = json.dumps({str(k): v for k, v in files.items()})
            obj["matpoint_frame_start"] = frame_start
        place(obj, rotation)
        collection.objects.link(obj)
        if ext == "obj":
            show_surface_frame(obj, context.scene.frame_current)
        made.append(obj)
    return made


# ---- spheres and the material ---------------------------------------------------------------------

def colour_material(attribute, low, high):
    """A material colouring by a point attribute over [low, high] (blue to red)."""
    mat = bpy.data.materials.new("matpoint colour")
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf = nodes.get("Principled BSDF")
    attr = nodes.new("ShaderNodeAttribute")
    attr.attribute_name = attribute
    scale = nodes.new("ShaderNodeMapRange")
    scale.inputs["From Min"].default_value = low
    scale.inputs["From Max"].default_value = high if high > low else low + 1
    ramp = nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.elements[0].color = (0.05, 0.15, 0.8, 1)
    ramp.color_ramp.elements[1].color = (0.85, 0.1, 0.05, 1)
    links.new(attr.outputs["Fac"], scale.inputs["Value"])
    links.new(scale.outputs["Result"], ramp.inputs["Fac"])
    links.new(ramp.outputs["Color"], bsdf.inputs["Base Color"])
    mat["matpoint_color_by"] = attribute
    return mat


def _socket(tree, in_out, name, kind):
    if hasattr(tree, "interface"):  # Blender 4
        return tree.interface.new_socket(name, in_out=in_out, socket_type=kind)
    return (tree.inputs if in_out == "INPUT" else tree.outputs).new(kind, name)


def sphere_nodes(radius, material):
    """Geometry Nodes: a sphere of `radius` on every vertex, realized so that the vertices'
    attributes reach the material."""
    tree = bpy.data.node_groups.new("matpoint spheres", "GeometryNodeTree")
    _socket(tree, "INPUT", "Geometry", "NodeSocketGeometry")
    _socket(tree, "OUTPUT", "Geometry", "NodeSocketGeometry")
    n = tree.nodes
    group_in, group_out = n.new("NodeGroupInput"), n.new("NodeGroupOutput")
    points = n.new("GeometryNodeMeshToPoints")
    sphere = n.new("GeometryNodeMeshIcoSphere")
    sphere.inputs["Radius"].default_value = radius
    sphere.inputs["Subdivisions"].default_value = 1
    instance = n.new("GeometryNodeInstanceOnPoints")
    realize = n.new("GeometryNodeRealizeInstances")
    set_material = n.new("GeometryNodeSetMaterial")
    set_material.inputs["Material"].default_value = material
    link = tree.links.new
    link(group_in.outputs[0], points.inputs["Mesh"])
    link(points.outputs["Points"], instance.inputs["Points"])
    link(sphere.outputs["Mesh"], instance.inputs["Instance"])
    link(instance.outputs["Instances"], realize.inputs["Geometry"])
    link(realize.outputs["Geometry"], set_material.inputs["Geometry"])
    link(set_material.outputs["Geometry"], group_out.inputs[0])
    return tree


# ---- the operator ------------------------------------------------------------------------------

COLOR_BY = [(k, k, "colour by " + k) for k in ("speed", "J", "material", "body", "plastic")]


class MATPOINT_OT_import_cache(bpy.types.Operator):
    """Import a matpoint run folder (particles.h5) as an animated point cloud, with its surface sequences"""
    bl_idname = "matpoint.import_cache"
    bl_label = "matpoint cache (particles.h5)"
    bl_options = {"REGISTER", "UNDO"}

    directory: StringProperty(name="Run folder", subtype="DIR_PATH", description="a matpoint run folder (or its particles.h5)")
    frame_start: IntProperty(name="Start frame", default=1, description="the Blender frame that shows cache frame 0")
    set_timeline: BoolProperty(name="Set the timeline", default=True, description="frame range and rate from the cache")
    spheres: BoolProperty(name="Spheres", default=False, description="a sphere of the particle radius on each particle (Geometry Nodes)")
    radius: FloatProperty(name="Radius", default=0.0, min=0.0, description="sphere radius [m]; 0: half the particle spacing")
    color_by: EnumProperty(name="Colour by", items=COLOR_BY, default="speed")
    surfaces: BoolProperty(name="Surfaces", default=True, description="the VDB/OBJ sequences exported into sub-folders")
    z_up: BoolProperty(name="Z up", default=True,
                       description="rotate the objects so that the cache's up (against gravity) is Blender's +Z "
                                   "(the vertices and attributes stay in the cache's axes)")

    def invoke(self, context, event):
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        if h5py is None:
            self.report({"ERROR"}, _h5py_error())
            return {"CANCELLED"}
        path = cache_file(self.directory)
        if not os.path.exists(path):
            self.report({"ERROR"}, "matpoint: %s: no particles.h5 there (a matpoint run folder?)" % path)
            return {"CANCELLED"}
        try:
            header = read_header(path)
        except (OSError, KeyError) as e:
            self.report({"ERROR"}, "matpoint: %s: not a matpoint cache (%s)" % (path, e))
            return {"CANCELLED"}
        scene = context.scene
        run = os.path.basename(os.path.dirname(os.path.abspath(path)))
        collection = bpy.data.collections.new("matpoint " + run)
        scene.collection.children.link(collection)
        mesh = bpy.data.meshes.new("matpoint particles")
        obj = bpy.data.objects.new("matpoint particles", mesh)
        obj["matpoint_cache"] = os.path.abspath(path)
        obj["matpoint_frames"] = header["frames"]
        obj["matpoint_frame_start"] = self.frame_start
        obj["matpoint_times"] = header["times"]
        obj["matpoint_materials"] = header["materials"]
        obj["matpoint_bodies"] = header["bodies"]
        rotation = up_rotation(header) if self.z_up else None
        place(obj, rotation)
        collection.objects.link(obj)
        if self.set_timeline:
            scene.frame_start = self.frame_start
            scene.frame_end = self.frame_start + header["frames"] - 1
            scene.render.fps = max(1, int(round(header["frame_rate"])))
            scene.render.fps_base = scene.render.fps / header["frame_rate"]
        k = cache_frame_for(obj, scene.frame_current)
        data = read_frame(path, k)
        set_frame_data(mesh, data)
        obj["matpoint_shown"] = k
        speed = np.linalg.norm(data["velocity"], axis=1)
        ranges = {"speed": (0.0, float(speed.max()) if speed.size else 1.0), "J": (0.8, 1.2),
                  "material": (0.0, max(1.0, len(header["materials"]) - 1.0)),
                  "body": (0.0, max(1.0, len(header["bodies"]) - 1.0)), "plastic": (0.0, 1.0)}
        mat = colour_material(self.color_by, *ranges[self.color_by])
        mesh.materials.append(mat)
        if self.spheres:
            spacing = header["dx"] / header["ppc"] ** (1.0 / header["dim"])
            modifier = obj.modifiers.new("matpoint spheres", "NODES")
            modifier.node_group = sphere_nodes(self.radius or 0.5 * spacing, mat)
        made = import_surfaces(context, os.path.dirname(os.path.abspath(path)), self.frame_start, collection,
                               rotation) if self.surfaces else []
        self.report({"INFO"}, "matpoint: %s: %d particles, %d frames%s" % (
            path, header["count"], header["frames"], ", surfaces: " + ", ".join(o.name for o in made) if made else ""))
        return {"FINISHED"}


def menu_import(self, context):
    self.layout.operator(MATPOINT_OT_import_cache.bl_idname, text="matpoint cache (particles.h5)")


def register():
    bpy.utils.register_class(MATPOINT_OT_import_cache)
    bpy.types.TOPBAR_MT_file_import.append(menu_import)
    if on_frame_change not in bpy.app.handlers.frame_change_pre:
        bpy.app.handlers.frame_change_pre.append(on_frame_change)


def unregister():
    if on_frame_change in bpy.app.handlers.frame_change_pre:
        bpy.app.handlers.frame_change_pre.remove(on_frame_change)
    bpy.types.TOPBAR_MT_file_import.remove(menu_import)
    bpy.utils.unregister_class(MATPOINT_OT_import_cache)


if __name__ == "__main__":  # blender --python tools/blender/matpoint_blender.py
    register()
