# hair-rig's Blender scene (thesis §5.1-5.2, issue 14): a particle-hair model from the pipeline's
# strands, rendered through every station's DSLR camera.
#
#   blender -b --factory-startup -P hair_scene.py -- --spec scene.json
#
# The spec (written by server/export/blender_scene.cc) holds everything in Blender's world frame
# (+Z up, metres): the guides (every one with the same number of keys), the emitter, the cameras,
# the lights, the hair colour, the render settings and the output paths. This script only builds
# and renders; it decides nothing the spec does not say. Outputs go to the paths the spec names
# (the C++ side gives temporary names and renames them when Blender succeeded).
#
# Query mode, for tests and the report:
#   blender -b FILE.blend --factory-startup -P hair_scene.py -- --query OUT.json
# writes the saved scene's particle systems (guide count, keys per guide, children) as JSON.
# Import mode:
#   blender -b --factory-startup -P hair_scene.py -- --import-abc FILE.abc --query OUT.json
# imports an Alembic file into an empty scene and writes what it holds (curves, their points).

import argparse
import json
import math
import os
import sys
import time

import bpy
import mathutils


STATS = {}


def resample(pts, count):
    """The polyline at `count` points evenly spaced along its length (first and last kept)."""
    acc = [0.0]
    for a, b in zip(pts, pts[1:]):
        acc.append(acc[-1] + (b - a).length)
    total = acc[-1]
    if total <= 0:
        return [pts[0].copy() for _ in range(count)]
    out, j = [], 0
    for i in range(count):
        s = total * i / (count - 1)
        while j < len(pts) - 2 and acc[j + 1] < s:
            j += 1
        seg = acc[j + 1] - acc[j]
        t = 0.0 if seg <= 0 else min(1.0, max(0.0, (s - acc[j]) / seg))
        out.append(pts[j].lerp(pts[j + 1], t))
    return out


def log(msg):
    print("hair_scene: " + msg, flush=True)


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="hair_scene.py")
    p.add_argument("--spec", help="the scene spec JSON")
    p.add_argument("--query", help="write what the open scene holds to this JSON file")
    p.add_argument("--import-abc", dest="import_abc", help="import this Alembic file before --query")
    return p.parse_args(argv)


def clear_scene():
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o, do_unlink=True)
    for coll in (bpy.data.meshes, bpy.data.materials, bpy.data.cameras, bpy.data.lights, bpy.data.particles, bpy.data.curves):
        for block in list(coll):
            coll.remove(block)


def matrix(rows):
    return mathutils.Matrix([list(r) for r in rows])


def make_emitter(spec):
    e = spec["emitter"]
    if e["type"] == "mesh":
        path = e["path"]
        ext = os.path.splitext(path)[1].lower()
        before = set(bpy.data.objects)
        if ext == ".obj":
            bpy.ops.wm.obj_import(filepath=path, forward_axis="Y", up_axis="Z")
        elif ext == ".ply":
            bpy.ops.import_mesh.ply(filepath=path)
        else:
            raise RuntimeError("head mesh " + path + ": expected .obj or .ply")
        new = [o for o in bpy.data.objects if o not in before and o.type == "MESH"]
        if not new:
            raise RuntimeError("head mesh " + path + ": no mesh object imported")
        obj = new[0]
        obj.matrix_world = matrix(e["world_from_mesh"])
        bpy.context.view_layer.objects.active = obj
        bpy.ops.object.select_all(action="DESELECT")
        obj.select_set(True)
        bpy.ops.object.transform_apply(location=True, rotation=True, scale=True)
    else:
        # The skull ellipsoid, shaped toward a head (§5.2.1): the top half as fitted; below the
        # equator the head goes on down to a chin and narrows toward the jaw, so hair that falls
        # past the ears lies along a head rather than curling under a ball.
        bpy.ops.mesh.primitive_uv_sphere_add(segments=48, ring_count=32, radius=1.0, location=(0, 0, 0))
        obj = bpy.context.active_object
        a = e["semi_axes"]  # along the world's x, y, z
        drop = e.get("lower_stretch", 1.35)
        taper = e.get("jaw_taper", 0.22)
        for v in obj.data.vertices:
            x, y, z = v.co
            if z < 0:
                t = -z
                z *= drop
                s = 1.0 - taper * t * t
                x *= s
                y *= s
            v.co = (x * a[0], y * a[1], z * a[2])
        obj.location = e["centre"]
        bpy.ops.object.transform_apply(location=True, rotation=True, scale=True)
    obj.name = "head"
    for p in obj.data.polygons:
        p.use_smooth = True
    return obj


def srgb_to_linear(c):
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def head_material(spec):
    m = bpy.data.materials.new("head")
    m.use_nodes = True
    bsdf = m.node_tree.nodes.get("Principled BSDF")
    skin = spec.get("head_rgb", [0.80, 0.62, 0.52])
    bsdf.inputs["Base Color"].default_value = [srgb_to_linear(c) for c in skin] + [1.0]
    bsdf.inputs["Roughness"].default_value = 0.6
    return m


def hair_material(spec):
    m = bpy.data.materials.new("hair")
    m.use_nodes = True
    nodes = m.node_tree.nodes
    for n in list(nodes):
        nodes.remove(n)
    out = nodes.new("ShaderNodeOutputMaterial")
    hb = nodes.new("ShaderNodeBsdfHairPrincipled")
    hb.parametrization = "COLOR"
    rgb = [srgb_to_linear(c) for c in spec["hair_rgb"]]
    hb.inputs["Color"].default_value = rgb + [1.0]
    hb.inputs["Roughness"].default_value = spec.get("hair_roughness", 0.4)
    hb.inputs["Radial Roughness"].default_value = spec.get("hair_radial_roughness", 0.3)
    m.node_tree.links.new(hb.outputs[0], out.inputs["Surface"])
    return m


def silhouette_material(name):
    # Emission, so the silhouette render needs no light paths: only its alpha matters.
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    nodes = m.node_tree.nodes
    for n in list(nodes):
        nodes.remove(n)
    out = nodes.new("ShaderNodeOutputMaterial")
    if name == "holdout":
        sh = nodes.new("ShaderNodeHoldout")
    else:
        sh = nodes.new("ShaderNodeEmission")
    m.node_tree.links.new(sh.outputs[0], out.inputs["Surface"])
    return m


def add_hair(emitter, spec):
    t0 = time.time()
    guides = spec["guides"]
    keys = spec["keys_per_guide"]
    r = spec["render"]
    mod = emitter.modifiers.new("hair", "PARTICLE_SYSTEM")
    psys = emitter.particle_systems[-1]
    ps = psys.settings
    ps.name = "hair"
    ps.type = "HAIR"
    ps.use_advanced_hair = True
    ps.count = len(guides)
    ps.hair_length = 0.1
    ps.hair_step = keys - 1
    ps.emit_from = "FACE"
    ps.use_emit_random = True
    ps.use_even_distribution = True
    ps.display_step = 3
    ps.render_step = r.get("render_step", 3)
    ps.use_hair_bspline = True  # §5.2.1: B-spline interpolation between the control points
    ps.material = 2
    ps.child_type = "SIMPLE"
    ps.child_nbr = r.get("display_children", min(r["children"], 10))
    ps.rendered_child_count = r["children"]
    ps.child_radius = r.get("child_radius", 0.4) * spec.get("child_radius_scale_m", 0.02)
    ps.child_roundness = 0.5
    ps.clump_factor = r.get("clump", 0.2)
    ps.roughness_1 = r.get("roughness", 0.002)
    ps.roughness_1_size = 1.0
    ps.root_radius = 1.0
    ps.tip_radius = r.get("tip_radius", 0.3)
    ps.radius_scale = r["strand_diameter_m"]
    ps.use_close_tip = False

    # Particles exist once the system is evaluated; toggling particle edit mode makes them
    # editable hair whose keys stay as set (the system is then "edited").
    bpy.context.view_layer.objects.active = emitter
    bpy.ops.object.select_all(action="DESELECT")
    emitter.select_set(True)
    te = bpy.context.scene.tool_settings.particle_edit
    bpy.ops.object.mode_set(mode="PARTICLE_EDIT")
    te.use_emitter_deflect = False
    te.use_preserve_root = False
    te.use_preserve_length = False
    bpy.ops.object.mode_set(mode="OBJECT")
    log("particle edit toggled in %.2f s" % (time.time() - t0))

    depsgraph = bpy.context.evaluated_depsgraph_get()
    eval_obj = emitter.evaluated_get(depsgraph)
    eval_mod = eval_obj.modifiers[mod.name]
    eval_psys = eval_obj.particle_systems[psys.name]
    particles = eval_psys.particles
    if len(particles) != len(guides):
        raise RuntimeError("the particle system made %d particles for %d guides" % (len(particles), len(guides)))
    inv = emitter.matrix_world.inverted()
    attach_m = spec.get("root_attach_m", 0.01)
    moved = extended = 0
    for p, g in zip(particles, guides):
        if len(p.hair_keys) != keys:
            raise RuntimeError("a particle has %d keys, expected %d" % (len(p.hair_keys), keys))
        pts = [inv @ mathutils.Vector(c) for c in g]
        if spec.get("roots_to_emitter", True):
            ok, loc, _, _ = emitter.closest_point_on_mesh(pts[0])
            if ok:
                d = loc - pts[0]
                if d.length <= attach_m:
                    # Near the scalp: moved onto it whole, as Blender's "connect hair" does.
                    pts = [q + d for q in pts]
                    moved += 1
                else:
                    # A piece that starts away from the scalp (the reconstruction lost its upper
                    # part): grown from the scalp's nearest point to its root, then resampled.
                    pts = resample([loc] + pts, keys)
                    extended += 1
        for k, co in zip(p.hair_keys, pts):
            k.co_object_set(eval_obj, eval_mod, p, co)
    STATS["roots_moved"] = moved
    STATS["roots_extended"] = extended
    bpy.ops.object.mode_set(mode="PARTICLE_EDIT")
    bpy.ops.object.mode_set(mode="OBJECT")
    log("%d guides of %d keys set; %d roots moved onto the emitter, %d strands grown from it (roots more than %.3f m away)" %
        (len(guides), keys, moved, extended, attach_m))
    return psys


def add_cameras(spec):
    cams = []
    for c in spec["cameras"]:
        data = bpy.data.cameras.new("station-%d" % c["station"])
        data.type = "PERSP"
        data.sensor_fit = "HORIZONTAL"
        data.sensor_width = c["sensor_width_mm"]
        data.lens = c["lens_mm"]
        data.shift_x = c["shift_x"]
        data.shift_y = c["shift_y"]
        data.clip_start = c.get("clip_start_m", 0.05)
        data.clip_end = c.get("clip_end_m", 20.0)
        obj = bpy.data.objects.new("camera-station-%d" % c["station"], data)
        bpy.context.scene.collection.objects.link(obj)
        obj.matrix_world = matrix(c["matrix_world"])
        cams.append((c, obj))
    return cams


def add_lights(spec):
    for i, l in enumerate(spec["lights"]):
        data = bpy.data.lights.new("light-%d" % (i + 1), type="AREA")
        data.energy = l["power_w"]
        data.size = l["size_m"]
        obj = bpy.data.objects.new("light-%d" % (i + 1), data)
        bpy.context.scene.collection.objects.link(obj)
        obj.location = l["location"]
        d = mathutils.Vector(l["target"]) - mathutils.Vector(l["location"])
        obj.rotation_euler = d.to_track_quat("-Z", "Y").to_euler()
    world = bpy.data.worlds.new("world") if not bpy.context.scene.world else bpy.context.scene.world
    bpy.context.scene.world = world
    world.use_nodes = True
    bg = world.node_tree.nodes.get("Background")
    amb = spec.get("ambient", 0.25)
    bg.inputs["Color"].default_value = (amb, amb, amb, 1.0)
    bg.inputs["Strength"].default_value = 1.0


def setup_render(spec, width, height, samples):
    sc = bpy.context.scene
    sc.render.engine = "CYCLES"
    sc.cycles.device = "CPU"
    sc.cycles.samples = samples
    sc.cycles.use_adaptive_sampling = False
    sc.cycles.use_denoising = False
    sc.cycles.use_preview_denoising = False
    for vl in sc.view_layers:
        vl.cycles.denoising_store_passes = False
        if hasattr(vl, "cycles") and hasattr(vl.cycles, "use_denoising"):
            vl.cycles.use_denoising = False
    sc.cycles.max_bounces = spec["render"].get("max_bounces", 4)
    # Few samples and thin glossy curves make fireflies; clamp them and blur glossy paths.
    sc.cycles.sample_clamp_direct = spec["render"].get("clamp_direct", 2.0)
    sc.cycles.sample_clamp_indirect = spec["render"].get("clamp_indirect", 1.0)
    sc.cycles.blur_glossy = spec["render"].get("filter_glossy", 1.0)
    sc.render.threads_mode = "FIXED"
    sc.render.threads = spec["render"].get("threads", 2)
    sc.render.resolution_x = width
    sc.render.resolution_y = height
    sc.render.resolution_percentage = 100
    sc.render.pixel_aspect_x = 1.0
    sc.render.pixel_aspect_y = 1.0
    sc.render.image_settings.file_format = "PNG"
    sc.render.image_settings.compression = 15
    sc.render.use_persistent_data = True
    sc.render.hair_type = "STRIP" if spec["render"].get("hair_shape", "thick") == "strip" else "STRAND"
    sc.cycles_curves.shape = "RIBBONS" if spec["render"].get("hair_shape", "thick") == "ribbon" else "THICK"
    sc.cycles_curves.subdivisions = 2


def render_to(path, camera, c):
    sc = bpy.context.scene
    sc.camera = camera
    sc.render.pixel_aspect_x = c.get("pixel_aspect_x", 1.0)
    sc.render.pixel_aspect_y = c.get("pixel_aspect_y", 1.0)
    sc.render.filepath = path
    bpy.ops.render.render(write_still=True)


def render_stations(spec, cams, emitter):
    sc = bpy.context.scene
    r = spec["render"]
    times = []
    mats = list(emitter.data.materials)
    # Beauty renders: the head and the hair, lit.
    sc.render.film_transparent = r.get("film_transparent", False)
    sc.render.image_settings.color_mode = "RGBA" if sc.render.film_transparent else "RGB"
    sc.cycles.samples = r["samples"]
    for c, obj in cams:
        t = time.time()
        render_to(c["output"], obj, c)
        times.append(time.time() - t)
        log("station %d rendered in %.2f s" % (c["station"], times[-1]))
    # Silhouettes: transparent film, the head a holdout, the hair emissive; alpha = visible hair.
    if any("silhouette" in c for c, _ in cams):
        emitter.data.materials[0] = silhouette_material("holdout")
        emitter.data.materials[1] = silhouette_material("emit")
        sc.render.film_transparent = True
        sc.render.image_settings.color_mode = "RGBA"
        sc.cycles.samples = r.get("silhouette_samples", 4)
        sc.cycles.max_bounces = 0
        for c, obj in cams:
            if "silhouette" not in c:
                continue
            t = time.time()
            render_to(c["silhouette"], obj, c)
            log("station %d silhouette in %.2f s" % (c["station"], time.time() - t))
        emitter.data.materials[0] = mats[0]
        emitter.data.materials[1] = mats[1]
        sc.render.film_transparent = r.get("film_transparent", False)
        sc.cycles.max_bounces = r.get("max_bounces", 4)
    return times


def simulate(spec, cams, emitter, psys):
    s = spec["simulate"]
    sc = bpy.context.scene
    frames = s["frames"]
    sc.frame_start = 1
    sc.frame_end = frames
    psys.use_hair_dynamics = True
    cloth = psys.cloth.settings
    cloth.quality = s.get("quality", 2)
    cloth.mass = 0.3
    cloth.bending_stiffness = s.get("bending_stiffness", 0.5)
    cloth.pin_stiffness = s.get("pin_stiffness", 1.0)
    psys.settings.effector_weights.gravity = 1.0
    sc.gravity = (0.0, 0.0, -9.81)
    cache = psys.point_cache
    cache.frame_start = 1
    cache.frame_end = frames
    # The head turn: about the world's vertical through the head's centre, there and back.
    pivot = mathutils.Vector(s["pivot"])
    turn = math.radians(s["turn_deg"])
    base = emitter.matrix_world.copy()
    for f, a in ((1, 0.0), (max(2, frames // 2), turn), (frames, 0.0)):
        m = mathutils.Matrix.Translation(pivot) @ mathutils.Matrix.Rotation(a, 4, "Z") @ mathutils.Matrix.Translation(-pivot) @ base
        emitter.matrix_world = m
        emitter.keyframe_insert(data_path="location", frame=f)
        emitter.keyframe_insert(data_path="rotation_euler", frame=f)
    emitter.matrix_world = base
    sc.frame_set(1)
    t = time.time()
    override = {"scene": sc, "active_object": emitter, "point_cache": cache}
    with bpy.context.temp_override(**override):
        bpy.ops.ptcache.bake(bake=True)
    log("simulation of %d frames baked in %.2f s" % (frames, time.time() - t))
    # Frames, small, through the first camera.
    c, cam = cams[0]
    # Cropped to the head and its hair (their bounds through the camera, with a margin), so
    # the small frames show the hair rather than the room.
    from bpy_extras.object_utils import world_to_camera_view
    pts = [emitter.matrix_world @ mathutils.Vector(b) for b in emitter.bound_box] + [mathutils.Vector(p) for g in spec["guides"] for p in g[::6]]
    uv = [world_to_camera_view(sc, cam, p) for p in pts]
    x0, x1 = max(0.0, min(q.x for q in uv) - 0.03), min(1.0, max(q.x for q in uv) + 0.03)
    y0, y1 = max(0.0, min(q.y for q in uv) - 0.03), min(1.0, max(q.y for q in uv) + 0.03)
    scale = 1.0 / max(1e-3, max(x1 - x0, y1 - y0))
    sc.render.resolution_x = int(s["width_px"] * scale)
    sc.render.resolution_y = int(s["height_px"] * scale)
    sc.render.use_border = True
    sc.render.use_crop_to_border = True
    sc.render.border_min_x, sc.render.border_max_x = x0, x1
    sc.render.border_min_y, sc.render.border_max_y = y0, y1
    sc.cycles.samples = s.get("samples", 8)
    sc.camera = cam
    sc.render.pixel_aspect_x = c.get("pixel_aspect_x", 1.0)
    sc.render.pixel_aspect_y = c.get("pixel_aspect_y", 1.0)
    os.makedirs(s["out_dir"], exist_ok=True)
    t = time.time()
    for f in range(1, frames + 1):
        sc.frame_set(f)
        sc.render.filepath = os.path.join(s["out_dir"], "frame-%04d.png" % f)
        bpy.ops.render.render(write_still=True)
    log("%d simulation frames rendered in %.2f s" % (frames, time.time() - t))
    sc.frame_set(1)


def build(spec):
    t0 = time.time()
    clear_scene()
    emitter = make_emitter(spec)
    emitter.data.materials.append(head_material(spec))
    emitter.data.materials.append(hair_material(spec))
    psys = add_hair(emitter, spec)
    cams = add_cameras(spec)
    add_lights(spec)
    r = spec["render"]
    setup_render(spec, r["width_px"], r["height_px"], r["samples"])
    log("scene built in %.2f s" % (time.time() - t0))
    out = spec["outputs"]
    times = render_stations(spec, cams, emitter)
    if spec.get("simulate"):
        simulate(spec, cams, emitter, psys)
    if out.get("alembic") and bpy.app.alembic.supported:
        t = time.time()
        sc = bpy.context.scene
        bpy.ops.object.select_all(action="DESELECT")
        # Alembic exports the hair's child paths as well; the display child count bounds it.
        bpy.ops.wm.alembic_export(filepath=out["alembic"], start=sc.frame_start, end=sc.frame_start, selected=False,
                                  export_hair=True, export_particles=False, uvs=False, normals=False, vcolors=False,
                                  apply_subdiv=False, as_background_job=False, evaluation_mode="RENDER" if r.get("alembic_render_children") else "VIEWPORT")
        log("alembic written in %.2f s" % (time.time() - t))
    if out.get("blend"):
        bpy.ops.wm.save_as_mainfile(filepath=out["blend"], compress=True, copy=True)
    if out.get("result"):
        with open(out["result"], "w") as f:
            json.dump(dict(STATS, render_s=times, total_s=time.time() - t0, blender_version=bpy.app.version_string,
                           alembic_supported=bool(bpy.app.alembic.supported)), f)


def query(path):
    res = {"blender_version": bpy.app.version_string, "objects": []}
    depsgraph = bpy.context.evaluated_depsgraph_get()
    for o in bpy.data.objects:
        e = {"name": o.name, "type": o.type}
        if o.type == "MESH" and o.particle_systems:
            ev = o.evaluated_get(depsgraph)
            e["particle_systems"] = []
            for ps in ev.particle_systems:
                keys = sorted({len(p.hair_keys) for p in ps.particles})
                e["particle_systems"].append({"name": ps.name, "type": ps.settings.type, "particles": len(ps.particles), "keys_per_particle": keys,
                                              "child_type": ps.settings.child_type, "rendered_children": ps.settings.rendered_child_count,
                                              "hair_step": ps.settings.hair_step})
        if o.type == "CURVES":
            e["curves"] = len(o.data.curves)
            e["points"] = len(o.data.points)
        if o.type == "CURVE":
            e["curves"] = len(o.data.splines)
            e["points"] = sum(len(s.points) for s in o.data.splines)
        res["objects"].append(e)
    with open(path, "w") as f:
        json.dump(res, f, indent=1)


def main():
    args = parse_args()
    if args.import_abc:
        clear_scene()
        bpy.ops.wm.alembic_import(filepath=args.import_abc, as_background_job=False)
    if args.spec:
        with open(args.spec) as f:
            spec = json.load(f)
        build(spec)
    if args.query:
        query(args.query)


try:
    main()
except Exception as e:  # a clear last line in the log, and a non-zero exit the C++ side reports
    import traceback
    traceback.print_exc()
    print("hair_scene: error: %s" % e, flush=True)
    sys.stdout.flush()
    os._exit(1)
