#!/usr/bin/env python3
"""Renders a glTF scene with Mitsuba 3, with the material mapping of the references in tests/data/reference
(their JSON lists it), so that photongi's reference can be checked against an independent renderer here.

  pip install mitsuba numpy   # 3.9.1 was used; the scalar_rgb variant (the LLVM ones need a newer libLLVM)
  tools/mitsuba-render.py SCENE.gltf -o OUT.exr [--width 160 --height 120] [--spp 512] [--max-depth 12]
                          [--integrator path|ptracer] [--seed 0] [--eye X,Y,Z --target X,Y,Z --fov DEG]
                          [--untinted-glass] [--json OUT.json]
                          [--env MAP.exr [--env-intensity S] [--env-rotate DEG] [--env-negative fold|clamp|keep]]
                          [--sky R,G,B]  (one of --env and --sky at most)
                          [--exr-compression piz|zip]

Mapping (glTF metallic-roughness, as docs/ARCHITECTURE.md "Units and conventions" and the references in
tests/data/reference):
- metallic 1: twosided(principled(metallic=1, base, roughness)); alpha = roughness^2.
- metallic 0, no transmission: twosided((1 - F0) diffuse(base) + GGX(alpha = max(roughness^2, 1e-4)) with the
  exact dielectric Fresnel of the IOR); see bsdf() for how the sum is built from Mitsuba's plugins.
- transmission: dielectric(ior), its transmittance tinted by the base colour like photongi (glTF), or plain
  with --untinted-glass as in the shared references' conversion.
- emission: an area emitter (emissiveFactor x KHR_materials_emissive_strength) on the side of the normals.
- KHR_lights_punctual lights: point and spot emitters (intensity in W/sr; spot cones in degrees, see build()),
  directional ones (irradiance in W/m2).
- --env MAP: Mitsuba's `envmap` (equirectangular EXR/HDR, linear radiance) scaled by --env-intensity, with
  to_world = rotate(+Y, --env-rotate degrees) (identity by default, photongi's convention): a world direction d
  (towards the sky) reads u = atan2(d.x, -d.z) / (2 pi) (wrapped to [0, 1)), v = acos(d.y) / pi, so the map's
  centre is seen looking along +Z, u = 0.25 along +X, u = 0.75 along -X, its top row is +Y; a camera looking
  along +Z sees the map's left half on the left of the image (checked with test maps, see
  tests/data/reference/EnvSpheres/README.md). Mitsuba interpolates the texels bilinearly (periodic in u) and
  importance-samples the map; column j is centred at u = (j + 0.5) / W, but row i at v = i / (H - 1): the first
  and last rows lie on the poles (a shift of up to half a texel in v from a texel-centred lookup; it changes the
  integral of the shipped maps by 0.01 to 0.16%). A positive --env-rotate turns the map about +Y
  counter-clockwise seen from above (+Z towards +X): what was seen along +Z is then seen along +X at 90 degrees.
  Texel channels below 0 (ringing of lossy encodings around bright texels: -12% of sky.exr's power) are
  folded into their neighbours before Mitsuba reads the map, as photongi does when it loads one
  (fold_negatives(): the map's integral stays, no texel is negative); --env-negative clamp sets them to 0 (adds
  their power), keep leaves them (Mitsuba then adds negative samples). The JSON says how many texels had one.
- --sky R,G,B: a `constant` emitter of that radiance from every direction (not with --env: Mitsuba takes one).
  A scene with an env or sky needs no other light.
The EXR is float32 RGB, PIZ-compressed by Mitsuba's writer, or ZIP with --exr-compression zip (written by
write_exr_zip() here; the Rust `exr` crate reads both). Only what the test scenes use is read: triangle meshes
with positions, normals and indices (buffers in files or data URIs), node matrices or TRS, the first camera (or
--eye/--target/--fov). `ptracer` is Mitsuba's particle tracer: where the camera sees only non-delta surfaces it
renders every path, point-light caustics included (what Mitsuba's hybrid of path and particle tracing renders
there).
"""
import argparse
import base64
import hashlib
import json
import os
import struct
import sys
import tempfile
import time
import zlib

import numpy as np


def write_exr_zip(path, rgb):
    """A scanline OpenEXR file, float32 B, G, R channels (EXR order: alphabetical), ZIP compression (zlib, 16
    lines per block, with EXR's byte split and delta predictor)."""
    h, w, _ = rgb.shape

    def attr(name, kind, value):
        return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(value)) + value

    chlist = b"".join(c.encode() + b"\0" + struct.pack("<i4x2i", 2, 1, 1) for c in "BGR") + b"\0"
    box = struct.pack("<4i", 0, 0, w - 1, h - 1)
    header = (struct.pack("<2i", 20000630, 2)
              + attr("channels", "chlist", chlist)
              + attr("compression", "compression", bytes([3]))
              + attr("dataWindow", "box2i", box)
              + attr("displayWindow", "box2i", box)
              + attr("lineOrder", "lineOrder", bytes([0]))
              + attr("pixelAspectRatio", "float", struct.pack("<f", 1.0))
              + attr("screenWindowCenter", "v2f", struct.pack("<2f", 0.0, 0.0))
              + attr("screenWindowWidth", "float", struct.pack("<f", 1.0))
              + b"\0")
    data = np.ascontiguousarray(rgb, dtype="<f4")
    chunks = []
    for y0 in range(0, h, 16):
        block = data[y0:y0 + 16]
        # Per line: all of B, then G, then R.
        raw = np.ascontiguousarray(block[:, :, ::-1].transpose(0, 2, 1)).tobytes()
        b = np.frombuffer(raw, dtype=np.uint8)
        split = np.concatenate([b[0::2], b[1::2]])
        pred = split.astype(np.int16)
        pred[1:] = (split[1:].astype(np.int16) - split[:-1].astype(np.int16) + 128 + 256) % 256
        packed = zlib.compress(pred.astype(np.uint8).tobytes(), 9)
        if len(packed) >= len(raw):
            packed = raw
        chunks.append(struct.pack("<2i", y0, len(packed)) + packed)
    offset = len(header) + 8 * len(chunks)
    table = b""
    for c in chunks:
        table += struct.pack("<Q", offset)
        offset += len(c)
    with open(path, "wb") as f:
        f.write(header + table + b"".join(chunks))


def fold_negatives(texels):
    """photongi's treatment of negative texel channels (src/scene/environment.rs fold_negatives), in the same
    order: each negative channel of a texel (row-major order) is set to 0 and its deficit (times sin theta of its
    row) taken from the positive values of that channel among its 8 neighbours (wrapping in longitude, clamped at
    the poles) in proportion to their power, so that the map's integral stays; what they cannot cover is dropped."""
    t = np.array(texels, dtype=np.float32)
    h, w, _ = t.shape
    row_sin = np.sin(np.pi * (np.arange(h) + 0.5) / h).astype(np.float32)
    for y, x in np.argwhere(np.any(t < 0.0, axis=2)):
        if t[y, x].min() >= 0.0:
            continue
        nbrs = sorted({(r, (x + dx) % w) for r in range(max(y - 1, 0), min(y + 2, h)) for dx in (w - 1, 0, 1)}
                      - {(y, x)})
        for c in range(3):
            deficit = -t[y, x, c] * row_sin[y]
            if deficit <= 0.0:
                continue
            t[y, x, c] = 0.0
            available = np.float32(sum(max(t[r, q, c], 0.0) * row_sin[r] for r, q in nbrs))
            keep = max(1.0 - deficit / available, 0.0) if available > 0.0 else 0.0
            for r, q in nbrs:
                if t[r, q, c] > 0.0:
                    t[r, q, c] *= keep
    return t


def load_gltf(path):
    with open(path) as f:
        g = json.load(f)
    base = os.path.dirname(path)
    buffers = []
    for b in g.get("buffers", []):
        if b["uri"].startswith("data:"):
            buffers.append(base64.b64decode(b["uri"].split(",", 1)[1]))
            continue
        with open(os.path.join(base, b["uri"]), "rb") as f:
            buffers.append(f.read())
    return g, buffers


def accessor(g, buffers, i):
    a = g["accessors"][i]
    v = g["bufferViews"][a["bufferView"]]
    n = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[a["type"]]
    dt = {5126: np.float32, 5125: np.uint32, 5123: np.uint16, 5121: np.uint8}[a["componentType"]]
    off = v.get("byteOffset", 0) + a.get("byteOffset", 0)
    stride = v.get("byteStride", 0)
    item = n * np.dtype(dt).itemsize
    buf = buffers[v["buffer"]]
    if stride and stride != item:
        rows = [np.frombuffer(buf, dtype=dt, count=n, offset=off + k * stride) for k in range(a["count"])]
        r = np.stack(rows)
    else:
        r = np.frombuffer(buf, dtype=dt, count=a["count"] * n, offset=off).reshape(-1, n)
    return r if n > 1 else r[:, 0]


def node_matrix(n):
    if "matrix" in n:
        return np.array(n["matrix"], dtype=np.float64).reshape(4, 4).T
    t = np.array(n.get("translation", [0, 0, 0]), dtype=np.float64)
    x, y, z, w = n.get("rotation", [0, 0, 0, 1])
    s = np.array(n.get("scale", [1, 1, 1]), dtype=np.float64)
    r = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    m = np.eye(4)
    m[:3, :3] = r * s
    m[:3, 3] = t
    return m


def walk(g):
    """(node, world matrix) for every node of the default scene."""
    scene = g["scenes"][g.get("scene", 0)] if "scenes" in g else {"nodes": list(range(len(g["nodes"])))}
    out = []

    def visit(i, parent):
        n = g["nodes"][i]
        m = parent @ node_matrix(n)
        out.append((n, m))
        for c in n.get("children", []):
            visit(c, m)

    for i in scene["nodes"]:
        visit(i, np.eye(4))
    return out


def write_ply(path, p, n, f):
    with open(path, "wb") as o:
        o.write((
            "ply\nformat binary_little_endian 1.0\n"
            f"element vertex {len(p)}\nproperty float x\nproperty float y\nproperty float z\n"
            "property float nx\nproperty float ny\nproperty float nz\n"
            f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n"
        ).encode())
        o.write(np.hstack([p, n]).astype("<f4").tobytes())
        faces = np.empty(len(f), dtype=[("c", "u1"), ("i", "<i4", 3)])
        faces["c"] = 3
        faces["i"] = f
        o.write(faces.tobytes())


def material_info(m):
    pbr = m.get("pbrMetallicRoughness", {})
    ext = m.get("extensions", {})
    base = pbr.get("baseColorFactor", [1, 1, 1, 1])[:3]
    info = {
        "base": [float(c) for c in base],
        "metallic": float(pbr.get("metallicFactor", 1.0)),
        "roughness": float(pbr.get("roughnessFactor", 1.0)),
        "ior": float(ext.get("KHR_materials_ior", {}).get("ior", 1.5)),
        "transmission": float(ext.get("KHR_materials_transmission", {}).get("transmissionFactor", 0.0)),
        "emission": [float(c) * float(ext.get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0))
                     for c in m.get("emissiveFactor", [0, 0, 0])],
    }
    return info


def bsdf(mi, info, tint_glass):
    rgb = lambda c: {"type": "rgb", "value": [float(x) for x in c]}
    alpha = info["roughness"] ** 2
    if info["transmission"] > 0.0:
        if not tint_glass:
            return {"type": "dielectric", "int_ior": info["ior"], "ext_ior": 1.0}, f"dielectric(ior={info['ior']:g})"
        return {"type": "dielectric", "int_ior": info["ior"], "ext_ior": 1.0,
                "specular_transmittance": rgb(info["base"])}, f"dielectric(ior={info['ior']:g}, tinted by base)"
    if info["metallic"] >= 0.5:
        if info["metallic"] != 1.0:
            sys.exit("only metallic 0 or 1 is mapped")
        return {"type": "twosided", "b": {"type": "principled", "base_color": rgb(info["base"]), "metallic": 1.0,
                                          "roughness": info["roughness"]}}, "twosided(principled(metallic=1))"
    if info["metallic"] != 0.0:
        sys.exit("only metallic 0 or 1 is mapped")
    f0 = ((info["ior"] - 1) / (info["ior"] + 1)) ** 2
    a = max(alpha, 1e-4)
    # (1 - F0) diffuse + GGX = blendbsdf(weight F0, diffuse, GGX / F0): the blend picks the GGX lobe with
    # probability F0 and the diffuse one otherwise, so a diffuse bounce keeps the throughput at the base colour
    # (a 50/50 blend of both doubled would multiply it by 1.92 every other bounce: fireflies in long paths).
    # Reflectances above 1 need a raw (unbounded) texture. (blendbsdf gives MIS the chosen lobe's density rather
    # than the mixture's; with the weight F0 the two differ by a few percent at most here, and direct light agrees
    # with photongi's and the shared references' to 0.2%.)
    raw = lambda c: {"type": "bitmap", "raw": True, "filter_type": "nearest",
                     "bitmap": mi.Bitmap(np.array(c, dtype=np.float32).reshape(1, 1, 3))}
    return {"type": "twosided", "b": {
        "type": "blendbsdf", "weight": f0,
        "a": {"type": "diffuse", "reflectance": raw(info["base"])},
        "b": {"type": "roughconductor", "distribution": "ggx", "alpha": a, "eta": info["ior"], "k": 0.0,
              "specular_reflectance": raw([1.0 / f0] * 3)},
    }}, f"twosided(sum((1-F0)*diffuse, ggx(alpha={a:g}, dielectric Fresnel ior={info['ior']:g})))"


def build(mi, args, tmp):
    g, buffers = load_gltf(args.scene)
    materials = [material_info(m) for m in g.get("materials", [])]
    for o in args.override:
        # MATERIAL_INDEX:key=value, e.g. 4:roughness=0.5 (for experiments)
        idx, kv = o.split(":", 1)
        k, v = kv.split("=")
        materials[int(idx)][k] = json.loads(v)
    scene = {"type": "scene"}
    mapping = {}
    camera = None
    for k, (node, m) in enumerate(walk(g)):
        if "camera" in node and camera is None:
            camera = (g["cameras"][node["camera"]], m)
        light = node.get("extensions", {}).get("KHR_lights_punctual")
        if light is not None:
            l = g["extensions"]["KHR_lights_punctual"]["lights"][light["light"]]
            c = np.array(l.get("color", [1, 1, 1])) * l.get("intensity", 1.0)
            rgb = {"type": "rgb", "value": c.tolist()}
            position, direction = m[:3, 3], m[:3, :3] @ np.array([0.0, 0.0, -1.0])
            direction /= np.linalg.norm(direction)
            if l["type"] == "point":
                scene[f"light{k}"] = {"type": "point", "position": position.tolist(), "intensity": rgb}
            elif l["type"] == "spot":
                # Mitsuba's falloff is linear in angle from beam_width to cutoff_angle, glTF's quadratic in the
                # cosine: they agree where the inner cone is close to the outer one (the test scenes').
                cone = l.get("spot", {})
                up = [0.0, 0.0, 1.0] if abs(direction[1]) > 0.9 else [0.0, 1.0, 0.0]
                scene[f"light{k}"] = {
                    "type": "spot", "intensity": rgb,
                    "cutoff_angle": float(np.degrees(cone.get("outerConeAngle", np.pi / 4))),
                    "beam_width": float(np.degrees(cone.get("innerConeAngle", 0.0))),
                    "to_world": mi.ScalarTransform4f().look_at(origin=position.tolist(),
                                                               target=(position + direction).tolist(), up=up)}
            elif l["type"] == "directional":
                scene[f"light{k}"] = {"type": "directional", "direction": direction.tolist(), "irradiance": rgb}
            else:
                sys.exit(f"light type {l['type']} is not mapped")
        if "mesh" not in node:
            continue
        for j, prim in enumerate(g["meshes"][node["mesh"]]["primitives"]):
            if prim.get("mode", 4) != 4:
                continue
            p = accessor(g, buffers, prim["attributes"]["POSITION"]).astype(np.float64)
            p = p @ m[:3, :3].T + m[:3, 3]
            idx = (accessor(g, buffers, prim["indices"]).reshape(-1, 3) if "indices" in prim
                   else np.arange(len(p)).reshape(-1, 3))
            if "NORMAL" in prim.get("attributes", {}):
                nrm = accessor(g, buffers, prim["attributes"]["NORMAL"]).astype(np.float64)
                nrm = nrm @ np.linalg.inv(m[:3, :3])
                nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-30)
            else:
                # Flat: split vertices per triangle, normals from the winding.
                p, idx = p[idx.reshape(-1)], np.arange(idx.size).reshape(-1, 3)
                t = p.reshape(-1, 3, 3)
                fn = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
                fn /= np.linalg.norm(fn, axis=1, keepdims=True)
                nrm = np.repeat(fn, 3, axis=0)
            ply = os.path.join(tmp, f"shape{k}_{j}.ply")
            write_ply(ply, p, nrm, idx)
            mat_index = prim.get("material")
            info = materials[mat_index] if mat_index is not None else material_info({})
            b, desc = bsdf(mi, info, args.tint_glass)
            shape = {"type": "ply", "filename": ply, "bsdf": b}
            if max(info["emission"]) > 0.0:
                shape["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": info["emission"]}}
            scene[f"shape{k}_{j}"] = shape
            name = g["materials"][mat_index].get("name", str(mat_index)) if mat_index is not None else "default"
            mapping[name] = {**info, "mitsuba": desc}
    if args.eye:
        eye, target, fov = args.eye, args.target, args.fov
        up = [0, 1, 0]
    elif camera is not None:
        cam, m = camera
        eye = m[:3, 3].tolist()
        target = (m[:3, :3] @ [0, 0, -1] + m[:3, 3]).tolist()
        up = (m[:3, :3] @ [0, 1, 0]).tolist()
        fov = np.degrees(cam["perspective"]["yfov"])
    else:
        sys.exit("no camera: give --eye, --target and --fov")
    scene["sensor"] = {
        "type": "perspective", "fov_axis": "y", "fov": float(fov),
        "to_world": mi.ScalarTransform4f().look_at(origin=eye, target=target, up=up),
        "film": {"type": "hdrfilm", "width": args.width, "height": args.height, "rfilter": {"type": "box"},
                 "pixel_format": "rgb"},
        "sampler": {"type": "independent", "sample_count": args.spp, "seed": args.seed},
    }
    if args.env:
        filename = os.path.abspath(args.env)
        texels = np.array(mi.Bitmap(filename), dtype=np.float32)[:, :, :3]
        negative = int(np.count_nonzero(np.any(texels < 0.0, axis=2)))
        args.env_negative_texels = negative
        if negative and args.env_negative != "keep":
            # Lossy (DWA) encoding leaves negative ringing around bright texels: Mitsuba's envmap would add it
            # with its sign (and warn of every negative sample).
            texels = fold_negatives(texels) if args.env_negative == "fold" else np.maximum(texels, 0.0)
            filename = os.path.join(tmp, f"env-{args.env_negative}.exr")
            mi.util.write_bitmap(filename, texels, write_async=False)
        scene["env"] = {"type": "envmap", "filename": filename, "scale": float(args.env_intensity),
                        "to_world": mi.ScalarTransform4f().rotate([0, 1, 0], float(args.env_rotate))}
    if args.sky:
        scene["sky"] = {"type": "constant", "radiance": {"type": "rgb", "value": [float(c) for c in args.sky]}}
    return scene, mapping


def render(mi, scene_dict, integrator, spp, seed):
    scene_dict = dict(scene_dict)
    scene_dict["integrator"] = integrator
    scene = mi.load_dict(scene_dict)
    # Several passes of fewer samples: the LLVM backend's per-pass memory stays small.
    passes = max(1, spp // 64)
    acc = None
    for k in range(passes):
        img = np.array(mi.render(scene, spp=spp // passes, seed=seed * 1000 + k))
        acc = img if acc is None else acc + img
    return acc / passes


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("-o", "--out", required=True)
    ap.add_argument("--width", type=int, default=160)
    ap.add_argument("--height", type=int, default=120)
    ap.add_argument("--spp", type=int, default=512)
    ap.add_argument("--max-depth", type=int, default=12)
    ap.add_argument("--integrator", choices=["path", "ptracer"], default="path")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--eye", type=lambda s: [float(x) for x in s.split(",")])
    ap.add_argument("--target", type=lambda s: [float(x) for x in s.split(",")])
    ap.add_argument("--fov", type=float)
    ap.add_argument("--variant", default="scalar_rgb")
    ap.add_argument("--override", action="append", default=[],
                    help="MATERIAL:key=json, e.g. 4:emission=[0,0,0] (experiments)")
    ap.add_argument("--untinted-glass", dest="tint_glass", action="store_false",
                    help="plain dielectric for transmission, as the shared references' conversion")
    ap.add_argument("--env", help="equirectangular environment map (EXR/HDR, linear radiance)")
    ap.add_argument("--env-intensity", type=float, default=1.0, help="scale of --env (envmap `scale`)")
    ap.add_argument("--env-rotate", type=float, default=0.0, help="rotation of --env about +Y, degrees")
    ap.add_argument("--env-negative", choices=["fold", "clamp", "keep"], default="fold",
                    help="negative texel channels of --env: fold into their neighbours as photongi does (default), "
                         "clamp to 0, or keep as stored")
    ap.add_argument("--sky", type=lambda s: [float(x) for x in s.split(",")],
                    help="R,G,B: a constant emitter (uniform sky) of that radiance")
    ap.add_argument("--exr-compression", choices=["piz", "zip"], default="piz",
                    help="piz: Mitsuba's writer; zip: written by this script (zlib)")
    ap.add_argument("--json")
    args = ap.parse_args()
    if args.sky is not None and len(args.sky) != 3:
        sys.exit("--sky takes R,G,B")
    if args.sky is not None and args.env:
        sys.exit("give --env or --sky, not both (a Mitsuba scene takes one environment emitter)")

    import mitsuba as mi
    mi.set_variant(args.variant)
    with tempfile.TemporaryDirectory() as tmp:
        scene, mapping = build(mi, args, tmp)
        t = time.time()
        integ = {"type": args.integrator, "max_depth": args.max_depth}
        img = render(mi, scene, integ, args.spp, args.seed)
        elapsed = time.time() - t
    rgb = img[:, :, :3].astype(np.float32)
    if args.exr_compression == "zip":
        if not args.out.lower().endswith(".exr"):
            sys.exit("--exr-compression zip writes EXR only")
        write_exr_zip(args.out, rgb)
    else:
        mi.util.write_bitmap(args.out, rgb, write_async=False)
    lum = float(np.mean(rgb @ np.array([0.2126, 0.7152, 0.0722])))
    report = {"scene": args.scene, "out": args.out, "width": args.width, "height": args.height, "spp": args.spp,
              "max_depth": args.max_depth, "integrator": args.integrator, "seed": args.seed,
              "variant": args.variant, "mitsuba": mi.__version__, "mean_luminance": lum,
              "time_render_s": round(elapsed, 3), "materials": mapping}
    if args.env:
        with open(args.env, "rb") as f:
            digest = hashlib.sha256(f.read()).hexdigest()
        report["env"] = {"file": args.env, "sha256": digest, "intensity": args.env_intensity,
                         "rotate_y_deg": args.env_rotate, "negative": args.env_negative,
                         "texels_with_negative_channels": args.env_negative_texels,
                         "mitsuba": "envmap(scale=intensity, to_world=rotate([0,1,0], rotate_y_deg))",
                         "mapping": "at rotate 0: u = atan2(d.x, -d.z)/(2 pi), v = acos(d.y)/pi; bilinear, "
                                    "column j centred at u = (j + 0.5)/W, row i at v = i/(H - 1)"}
    if args.sky:
        report["sky"] = {"radiance": args.sky, "mitsuba": "constant(radiance)"}
    if args.env or args.sky:
        report["exr_compression"] = args.exr_compression
    print(json.dumps({k: report[k] for k in ("out", "integrator", "max_depth", "spp", "mean_luminance",
                                             "time_render_s")}))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
