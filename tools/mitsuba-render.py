#!/usr/bin/env python3
"""Renders a glTF scene with Mitsuba 3, with the material mapping of the references in tests/data/reference
(their JSON lists it), so that photongi's reference can be checked against an independent renderer here.

  pip install mitsuba numpy   # 3.9.1 was used; the scalar_rgb variant (the LLVM ones need a newer libLLVM)
  tools/mitsuba-render.py SCENE.gltf -o OUT.exr [--width 160 --height 120] [--spp 512] [--max-depth 12]
                          [--integrator auto|path|volpath|ptracer] [--seed 0]
                          [--eye X,Y,Z --target X,Y,Z --fov DEG]
                          [--untinted-glass] [--json OUT.json]
                          [--env MAP.exr [--env-intensity S] [--env-rotate DEG] [--env-negative fold|clamp|keep]]
                          [--sky R,G,B]  (one of --env and --sky at most)
                          [--exr-compression piz|zip] [--sun DX,DY,DZ:ILLUMINANCE[:R,G,B]]...
                          [--normalmap-plugin gltf|mitsuba] [--no-normalmap]
                          [--normalmap-flip-green] [--normalmap-flip-red] [--normalmap-horizon shading|geometric]
  tools/mitsuba-render.py --self-test [--photongi BIN] [--self-test-dir DIR]   (see self_test())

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
- --sun DX,DY,DZ:ILLUMINANCE[:R,G,B]: a `directional` emitter travelling along D, irradiance ILLUMINANCE x RGB
  (photongi's --sun). Repeatable.
- Textures (textured_bsdf(); materials without textures keep the mapping above): baseColorTexture (sRGB decoded
  here, times baseColorFactor), metallicRoughnessTexture (B metallic, G roughness, linear, times the factors) and
  normalTexture (with its scale) as Mitsuba `bitmap` textures of float texels (bilinear, or nearest for glTF's
  magFilter NEAREST; no mipmaps; the sampler's wrap mode), read from the one TEXCOORD set they name (the PLY's
  u, v as glTF has them: Mitsuba's bitmap puts uv (0, 0) at the image's top-left, as glTF does). Texels below
  alpha = roughness^2 = 1e-3 are mirrors (delta lobes), as in photongi. The normal map goes through
  `gltf_normalmap` (a Python BSDF adapter defined here: Mitsuba's `normalmap` frame without the shadow-terminator
  factor Mitsuba 3.9 multiplies in, and by default photongi's treatment of directions below the surface, see
  register_gltf_normalmap()), or Mitsuba's own with --normalmap-plugin mitsuba. Its frame is glTF's: tangent
  along dp/du, bitangent n x tangent, toward decreasing v for glTF's (left-handed) uv layout; gltf_normalmap
  negates y where the uvs are mirrored (right-handed), as MikkTSpace's bitangent sign does (Mitsuba's normalmap
  does not). occlusionTexture is not read (a path tracer needs none); emissiveTexture, KHR_texture_transform and
  different wrap modes in s and t are refused. --self-test checks these conventions on test quads
  (tests/data/reference/NormalTangentTest/README.md).
- alphaMode (alpha_bsdf()), as photongi defines it: alpha = baseColorFactor.a x baseColorTexture.a (COLOR_0
  alpha below 1 is refused). OPAQUE: ignored. BLEND: Mitsuba's `mask` (opacity = alpha, the base colour
  texture's sampler) around the material: the surface is there with probability alpha, else the ray goes straight
  through (stochastic transmission). MASK: `mask` with a binary opacity, the surface there where alpha >=
  alphaCutoff (default 0.5) and not at all elsewhere: exact for NEAREST-sampled textures (texels thresholded);
  for bilinear ones the alpha is upsampled bilinearly (8 to 64 times per side up to 512 texels, 4 at 1024, 2 at
  2048: mask_upsample()) and thresholded, read nearest (the cut is right to that fraction of a texel). Such
  scenes render with Mitsuba's `volpath` (--integrator auto): its shadow rays go through null (mask) events,
  weighted by 1 - opacity, and those events do not count toward max_depth (so direct.exr has the direct light
  of what is seen through a hole); `path` would take every surface as opaque for shadow rays and count passes as
  bounces. Emission on such a material is refused.
The EXR is float32 RGB, PIZ-compressed by Mitsuba's writer, or ZIP with --exr-compression zip (written by
write_exr_zip() here; the Rust `exr` crate reads both). Only what the test scenes use is read: triangle meshes
with positions, normals, texture coordinates and indices (.gltf with buffers in files or data URIs, or .glb),
node matrices or TRS, the first camera (or --eye/--target/--fov). `ptracer` is Mitsuba's particle tracer: where
the camera sees only non-delta surfaces it renders every path, point-light caustics included (what Mitsuba's
hybrid of path and particle tracing renders there).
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
import urllib.parse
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
    """The glTF JSON and its buffers, from a .gltf (buffers in files or data URIs) or a .glb (JSON chunk, then the
    BIN chunk as the buffer without a uri)."""
    with open(path, "rb") as f:
        data = f.read()
    base = os.path.dirname(path)
    binary = None
    if data[:4] == b"glTF":
        _, length = struct.unpack("<II", data[4:12])
        g, off = None, 12
        while off + 8 <= min(length, len(data)):
            size, kind = struct.unpack("<II", data[off:off + 8])
            chunk = data[off + 8:off + 8 + size]
            if kind == 0x4E4F534A and g is None:
                g = json.loads(chunk)
            elif kind == 0x004E4942 and binary is None:
                binary = chunk
            off += 8 + size
        if g is None:
            sys.exit(f"{path}: GLB without a JSON chunk")
    else:
        g = json.loads(data)
    buffers = []
    for b in g.get("buffers", []):
        if "uri" not in b:
            if binary is None:
                sys.exit(f"{path}: a buffer without uri and no GLB BIN chunk")
            buffers.append(binary)
        elif b["uri"].startswith("data:"):
            buffers.append(base64.b64decode(b["uri"].split(",", 1)[1]))
        else:
            with open(os.path.join(base, urllib.parse.unquote(b["uri"])), "rb") as f:
                buffers.append(f.read())
    g["_base"] = base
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
    if a.get("normalized") and dt in (np.uint8, np.uint16):
        r = r.astype(np.float64) / np.iinfo(dt).max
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


def write_ply(path, p, n, f, uv=None):
    """A binary PLY of the triangles f over positions p and normals n, with the texture coordinates uv (u, v
    properties, as glTF's TEXCOORD_0: Mitsuba's PLY reader keeps them as they are, see the README of
    tests/data/reference/NormalTangentTest) when given."""
    with open(path, "wb") as o:
        o.write((
            "ply\nformat binary_little_endian 1.0\n"
            f"element vertex {len(p)}\nproperty float x\nproperty float y\nproperty float z\n"
            "property float nx\nproperty float ny\nproperty float nz\n"
            + ("property float u\nproperty float v\n" if uv is not None else "")
            + f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n"
        ).encode())
        o.write(np.hstack([p, n] + ([uv] if uv is not None else [])).astype("<f4").tobytes())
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
        "alpha_mode": m.get("alphaMode", "OPAQUE"),
    }
    if info["alpha_mode"] not in ("OPAQUE", "MASK", "BLEND"):
        sys.exit(f"alphaMode {info['alpha_mode']} is not glTF's")
    if info["alpha_mode"] != "OPAQUE":
        info["alpha"] = float(pbr.get("baseColorFactor", [1, 1, 1, 1])[3])
    if info["alpha_mode"] == "MASK":
        info["alpha_cutoff"] = float(m.get("alphaCutoff", 0.5))
    for key, t in (("base_texture", pbr.get("baseColorTexture")), ("mr_texture", pbr.get("metallicRoughnessTexture")),
                   ("normal_texture", m.get("normalTexture"))):
        if t is None:
            continue
        if "KHR_texture_transform" in t.get("extensions", {}):
            sys.exit("KHR_texture_transform is not mapped")
        info[key] = {"index": int(t["index"]), "texCoord": int(t.get("texCoord", 0))}
        if key == "normal_texture":
            info[key]["scale"] = float(t.get("scale", 1.0))
    if "emissiveTexture" in m:
        sys.exit("emissiveTexture is not mapped")
    return info


# Below this GGX alpha a lobe is a perfect mirror (a delta, which punctual lights cannot hit), as in photongi
# (glsl/common/brdf.glsl MIN_ALPHA). Used for textured materials only (see textured_bsdf()).
MIN_ALPHA = 1e-3


def srgb_to_linear(c):
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


class Textures:
    """The glTF's textures as float texel arrays (rows top to bottom as stored in the image, the values as encoded,
    0..1) with their samplers, decoded once each."""

    def __init__(self, g, buffers):
        self.g, self.buffers, self.cache, self.alphas = g, buffers, {}, {}

    def image_bytes(self, i):
        im = self.g["images"][i]
        if "bufferView" in im:
            v = self.g["bufferViews"][im["bufferView"]]
            off = v.get("byteOffset", 0)
            return self.buffers[v["buffer"]][off:off + v["byteLength"]]
        uri = im["uri"]
        if uri.startswith("data:"):
            return base64.b64decode(uri.split(",", 1)[1])
        with open(os.path.join(self.g["_base"], urllib.parse.unquote(uri)), "rb") as f:
            return f.read()

    def get(self, index):
        """(H x W x 3 float32 texels, sampler {"wrap": glTF wrap mode, "nearest": bool}, source description)."""
        if index not in self.cache:
            from PIL import Image
            import io
            t = self.g["textures"][index]
            if "source" not in t:
                sys.exit(f"texture {index} has no source (only PNG/JPEG sources are mapped)")
            data = self.image_bytes(t["source"])
            img = Image.open(io.BytesIO(data))
            rgba = np.asarray(img.convert("RGBA"), dtype=np.float32) / 255.0
            texels = np.ascontiguousarray(rgba[:, :, :3])
            self.alphas[index] = np.ascontiguousarray(rgba[:, :, 3])
            smp = self.g["samplers"][t["sampler"]] if "sampler" in t else {}
            wrap_s, wrap_t = smp.get("wrapS", 10497), smp.get("wrapT", 10497)
            if wrap_s != wrap_t:
                sys.exit(f"texture {index}: wrapS != wrapT is not mapped (Mitsuba's bitmap has one wrap mode)")
            sampler = {"wrap": {10497: "repeat", 33648: "mirror", 33071: "clamp"}[wrap_s],
                       "nearest": smp.get("magFilter") == 9728}
            desc = {"texture": index, "image": t["source"], "size": [img.width, img.height], "mode": img.mode,
                    "sha256": hashlib.sha256(data).hexdigest(), "wrap": sampler["wrap"],
                    "filter": "nearest" if sampler["nearest"] else "bilinear (no mipmaps)"}
            self.cache[index] = (texels, sampler, desc)
        return self.cache[index]

    def alpha(self, index):
        """(H x W float32 alpha, 1 where the image has none; sampler; source description) of texture index."""
        _, sampler, desc = self.get(index)
        return self.alphas[index], sampler, desc


def fitted_conductor_table():
    """(F0 grid, n, k): for each F0, the complex IOR n + ik (Gulbrandsen's parametrisation by reflectivity F0 and
    edge tint g, g searched) whose exact conductor Fresnel is closest to Schlick's F0 + (1 - F0)(1 - c)^5 (max
    error over cos c in [0.1, 1]): how a Mitsuba `conductor` (a delta) stands for a mirror-smooth glTF metal. The
    error is below 0.035 everywhere (0.02 for c >= 0.2)."""
    f0 = np.linspace(0.0, 0.9999, 2001)[:, None]
    g = np.linspace(0.0, 1.0, 201)[None, :]
    n = g * (1 - f0) / (1 + f0) + (1 - g) * (1 + np.sqrt(f0)) / (1 - np.sqrt(f0))
    k = np.sqrt(np.maximum((f0 * (n + 1) ** 2 - (n - 1) ** 2) / (1 - f0), 0.0))
    c = np.linspace(0.1, 1.0, 46)
    err = np.zeros(n.shape)
    for ci in c:
        eta = n + 1j * k
        t = np.sqrt(eta * eta - (1 - ci * ci))
        rs = (ci - t) / (ci + t)
        rp = (eta * eta * ci - t) / (eta * eta * ci + t)
        fres = 0.5 * (np.abs(rs) ** 2 + np.abs(rp) ** 2)
        err = np.maximum(err, np.abs(fres - (f0 + (1 - f0) * (1 - ci) ** 5)))
    best = np.argmin(err, axis=1)
    rows = np.arange(len(f0))
    return f0[:, 0], n[rows, best], k[rows, best]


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


def register_gltf_normalmap(mi, horizon="geometric"):
    """Registers `gltf_normalmap`: glTF's normal mapping as a Mitsuba BSDF adapter (Python). It perturbs the shading
    frame as Mitsuba's `normalmap` does (the texel, 2 x - 1 normalised, in the shading frame s = dp/du made
    orthogonal to n, t = n x s, n), with the texel's y negated where the uv frame is mirrored (right-handed about the
    normal), so that the bitangent points toward decreasing v everywhere as glTF's MikkTSpace frame does, and
    without the factor Mitsuba 3.9's `normalmap` puts on every value: a GGX Smith G1 of wo against the unperturbed
    normal, with alpha^2 = min(tan^2(theta_d) / 8, 1), theta_d the angle between the two normals (a
    shadow-terminator softening, after Chiang et al. 2019 "Taming the shadow terminator"; measured in the README of
    tests/data/reference/NormalTangentTest). glTF has no such term, nor has photongi.
    Where a direction lies above the mapped normal but below the surface (glTF leaves it open), horizon "geometric"
    (the default, --normalmap-horizon) does what photongi's path tracer does (glsl/pathtrace.comp): BSDF samples go
    on wherever the nested BSDF sends them, through the surface when below it, and eval/pdf (light sampling) need
    wi and wo on the same side of the geometric normal. "shading" is Mitsuba's normalmap's test: wi and wo on the
    same side of both the unperturbed and the mapped shading frame, else the sample is dropped (black where a mapped
    mirror reflects the camera ray below the surface: the rims of NormalTangentTest's mirror bumps)."""
    import drjit as dr
    geometric = horizon == "geometric"

    class GltfNormalMap(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.nested = props["bsdf"]
            self.normalmap = props["normalmap"]
            self.m_components = [self.nested.flags(i) for i in range(self.nested.component_count())]
            self.m_flags = self.nested.flags()

        def perturbed(self, si, active):
            n = mi.Vector3f(self.normalmap.eval(si, active)) * 2.0 - 1.0
            # glTF's bitangent points toward decreasing v. Mitsuba's t = n x s does where the uv frame is
            # left-handed about the normal (glTF's layout: u right, v down); where it is mirrored, flip the texel's
            # y (what MikkTSpace's bitangent sign does).
            mirrored = dr.dot(dr.cross(si.dp_du, si.dp_dv), si.sh_frame.n) > 0.0
            n = dr.normalize(mi.Vector3f(n.x, dr.select(mirrored, -n.y, n.y), n.z))
            s = dr.normalize(mi.Vector3f(1.0, 0.0, 0.0) - n * n.x)
            local = mi.Frame3f(s, dr.cross(n, s), n)
            psi = mi.SurfaceInteraction3f(si)
            psi.sh_frame = mi.Frame3f(si.to_world(local.s), si.to_world(local.t), si.to_world(local.n))
            psi.wi = local.to_local(si.wi)
            return local, psi

        def sample(self, ctx, si, sample1, sample2, active=True):
            local, psi = self.perturbed(si, active)
            bs, weight = self.nested.sample(ctx, psi, sample1, sample2, active)
            wo = local.to_world(bs.wo)
            ok = active & (geometric | (mi.Frame3f.cos_theta(bs.wo) * mi.Frame3f.cos_theta(wo) > 0.0))
            bs.wo = wo
            return bs, dr.select(ok, weight, 0.0)

        def visible(self, si, wo, pwo, active):
            if geometric:
                return active & (dr.dot(si.n, si.to_world(wo)) * dr.dot(si.n, si.to_world(si.wi)) > 0.0)
            return active & (mi.Frame3f.cos_theta(wo) * mi.Frame3f.cos_theta(pwo) > 0.0)

        def eval(self, ctx, si, wo, active=True):
            local, psi = self.perturbed(si, active)
            pwo = local.to_local(wo)
            ok = self.visible(si, wo, pwo, active)
            return dr.select(ok, self.nested.eval(ctx, psi, pwo, ok), 0.0)

        def pdf(self, ctx, si, wo, active=True):
            local, psi = self.perturbed(si, active)
            pwo = local.to_local(wo)
            ok = self.visible(si, wo, pwo, active)
            return dr.select(ok, self.nested.pdf(ctx, psi, pwo, ok), 0.0)

        def eval_pdf(self, ctx, si, wo, active=True):
            local, psi = self.perturbed(si, active)
            pwo = local.to_local(wo)
            ok = self.visible(si, wo, pwo, active)
            value, pdf = self.nested.eval_pdf(ctx, psi, pwo, ok)
            return dr.select(ok, value, 0.0), dr.select(ok, pdf, 0.0)

        def traverse(self, callback):
            pass

        def to_string(self):
            return "GltfNormalMap[]"

    mi.register_bsdf("gltf_normalmap", lambda props: GltfNormalMap(props))


def textured_bsdf(mi, info, textures, args):
    """The mapping of a material with textures (base colour, metallic-roughness, normal map), texel by texel as
    bsdf() maps constant ones, with mirror lobes as photongi has them:
    - base = baseColorFactor x the texture (sRGB decoded here to linear, exactly); metallic = metallicFactor x B,
      roughness = roughnessFactor x G of the metallic-roughness texture (linear); alpha = roughness^2.
    - dielectric: blendbsdf(weight F0, diffuse(base), specular / F0) as in bsdf(), the specular lobe
      roughconductor(alpha texture, eta = ior, k = 0) where alpha >= MIN_ALPHA and a smooth conductor (a delta
      with the same exact dielectric Fresnel) where alpha < MIN_ALPHA, blended by a mask texture of the texels below.
    - metal: principled(metallic = 1, base_color, roughness) where alpha >= MIN_ALPHA, and below it a smooth
      `conductor` whose eta, k textures are fitted per texel and channel to Schlick's Fresnel of F0 = base
      (fitted_conductor_table(): within 0.02 of it for cos >= 0.2), blended by the same mask.
    - metallic between 0 and 1: blendbsdf(weight metallic texture, dielectric, metal) (photongi mixes the two
      BRDFs linearly by metallic).
    - normal map: gltf_normalmap(twosided(...)) (or Mitsuba's normalmap with --normalmap-plugin mitsuba), the
      texture ((2 texel - 1) (scale, scale, 1) + 1) / 2 raw, its green (red) channel negated with
      --normalmap-flip-green (--normalmap-flip-red). Both read the texel in Mitsuba's shading frame (s = dp/du made
      orthogonal to the normal, t = n x s, n), which is glTF's (tangent toward increasing u, bitangent toward
      decreasing v) for uvs laid as glTF's are (v down the image, the uv frame left-handed about the front normal);
      gltf_normalmap also where they are mirrored. Checked with tilted texels (--self-test). Mitsuba's s is per
      triangle (its dp/du), photongi's tangent MikkTSpace's per vertex, interpolated.
    Textures are Mitsuba `bitmap`s of float texels (raw: no colour conversion by Mitsuba), bilinear (or nearest,
    glTF magFilter NEAREST), no mipmaps, with the sampler's wrap mode. The texture's top row is uv v = 0 (glTF's
    convention; Mitsuba's bitmap reads row floor(v H) from the top, checked in that README)."""
    rgb = lambda c: {"type": "rgb", "value": [float(x) for x in c]}
    desc = {}

    def bitmap(arr, sampler):
        arr = np.ascontiguousarray(arr, dtype=np.float32)
        if arr.ndim == 2:
            arr = arr[:, :, None]
        return {"type": "bitmap", "raw": True, "bitmap": mi.Bitmap(arr),
                "filter_type": "nearest" if sampler["nearest"] else "bilinear", "wrap_mode": sampler["wrap"]}

    def const1(x):
        return float(x)

    base_const = np.array(info["base"], dtype=np.float64)
    if "base_texture" in info:
        texels, smp, d = textures.get(info["base_texture"]["index"])
        base_arr = (srgb_to_linear(texels) * base_const).astype(np.float32)
        base_smp = smp
        desc["base_texture"] = d
    else:
        base_arr, base_smp = None, None
    if "mr_texture" in info:
        texels, mr_smp, d = textures.get(info["mr_texture"]["index"])
        metal_arr = np.clip(texels[:, :, 2] * info["metallic"], 0.0, 1.0)
        rough_arr = np.clip(texels[:, :, 1] * info["roughness"], 0.0, 1.0)
        desc["mr_texture"] = d
    else:
        metal_arr = rough_arr = mr_smp = None

    def base_tex():
        return bitmap(base_arr, base_smp) if base_arr is not None else rgb(base_const)

    metallic_values = metal_arr.ravel() if metal_arr is not None else np.array([info["metallic"]])
    rough_values = rough_arr if rough_arr is not None else np.array([[info["roughness"]]])
    alpha_values = rough_values ** 2
    mirror_values = (alpha_values < MIN_ALPHA).astype(np.float32)
    some_mirror, all_mirror = bool(mirror_values.max() > 0.0), bool(mirror_values.min() > 0.0)
    mirror_tex = (bitmap(mirror_values, mr_smp) if rough_arr is not None else const1(mirror_values.ravel()[0]))

    def blend(weight, a, b, some_b, all_b):
        if not some_b:
            return a
        if all_b:
            return b
        return {"type": "blendbsdf", "weight": weight, "a": a, "b": b}

    def raw(c):
        return {"type": "bitmap", "raw": True, "filter_type": "nearest",
                "bitmap": mi.Bitmap(np.array(c, dtype=np.float32).reshape(1, 1, 3))}

    parts = []
    dielectric = metal = None
    if metallic_values.min() < 1.0:
        f0 = ((info["ior"] - 1) / (info["ior"] + 1)) ** 2
        alpha_tex = (bitmap(np.maximum(alpha_values, MIN_ALPHA), mr_smp) if rough_arr is not None
                     else const1(max(alpha_values.ravel()[0], MIN_ALPHA)))
        rough_spec = {"type": "roughconductor", "distribution": "ggx", "alpha": alpha_tex, "eta": info["ior"],
                      "k": 0.0, "specular_reflectance": raw([1.0 / f0] * 3)}
        smooth_spec = {"type": "conductor", "eta": info["ior"], "k": 0.0, "specular_reflectance": raw([1.0 / f0] * 3)}
        dielectric = {"type": "blendbsdf", "weight": f0, "a": {"type": "diffuse", "reflectance": base_tex()},
                      "b": blend(mirror_tex, rough_spec, smooth_spec, some_mirror, all_mirror)}
        parts.append(f"dielectric: blendbsdf(F0={f0:g}, diffuse(base), ggx(alpha texture, exact Fresnel ior="
                     f"{info['ior']:g})/F0" + (", smooth where alpha < 1e-3" if some_mirror else "") + ")")
    if metallic_values.max() > 0.0:
        rough_tex = bitmap(rough_arr, mr_smp) if rough_arr is not None else const1(rough_values.ravel()[0])
        rough_metal = {"type": "principled", "base_color": base_tex(), "metallic": 1.0, "roughness": rough_tex}
        smooth_metal = None
        if some_mirror:
            grid, tn, tk = fitted_conductor_table()
            if base_arr is not None:
                f0 = np.clip(base_arr, 0.0, 0.9999)
                eta_tex = bitmap(np.interp(f0, grid, tn), base_smp)
                k_tex = bitmap(np.interp(f0, grid, tk), base_smp)
            else:
                f0 = np.clip(base_const, 0.0, 0.9999)
                eta_tex, k_tex = rgb(np.interp(f0, grid, tn)), rgb(np.interp(f0, grid, tk))
            smooth_metal = {"type": "conductor", "eta": eta_tex, "k": k_tex}
        metal = blend(mirror_tex, rough_metal, smooth_metal, some_mirror, all_mirror)
        parts.append("metal: principled(metallic=1, base, roughness)"
                     + (", smooth conductor (n, k fitted to Schlick of F0 = base) where alpha < 1e-3"
                        if some_mirror else ""))
    metallic_tex = bitmap(metal_arr, mr_smp) if metal_arr is not None else const1(info["metallic"])
    if dielectric is None:
        b = metal
    elif metal is None:
        b = dielectric
    else:
        b = {"type": "blendbsdf", "weight": metallic_tex, "a": dielectric, "b": metal}
        parts.insert(0, "blendbsdf(weight metallic)")
    b = {"type": "twosided", "b": b}
    text = "twosided(" + "; ".join(parts) + ")"
    if "normal_texture" in info:
        texels, smp, d = textures.get(info["normal_texture"]["index"])
        scale = info["normal_texture"]["scale"]
        m = (2.0 * texels.astype(np.float64) - 1.0) * np.array([scale, scale, 1.0])
        if args.normalmap_flip_red:
            m[:, :, 0] *= -1.0
        if args.normalmap_flip_green:
            m[:, :, 1] *= -1.0
        plugin = "gltf_normalmap" if args.normalmap_plugin == "gltf" else "normalmap"
        b = {"type": plugin, "normalmap": bitmap((m + 1.0) / 2.0, smp), "bsdf": b}
        text = (f"{plugin}(scale={scale:g}" + (", red flipped" if args.normalmap_flip_red else "")
                + (", green flipped" if args.normalmap_flip_green else "") + ", " + text + ")")
        desc["normal_texture"] = {**d, "scale": scale, "flip_red": args.normalmap_flip_red,
                                  "flip_green": args.normalmap_flip_green, "plugin": plugin,
                                  "horizon": args.normalmap_horizon if plugin == "gltf_normalmap" else "shading"}
    if some_mirror:
        desc["mirror_texels"] = float(mirror_values.mean())
    return b, text, desc


def mask_upsample(h, w):
    """How many times per side a bilinearly filtered alpha texture under alphaMode MASK is upsampled before it is
    thresholded (alpha_bsdf()): 4096 texels a side at most, at most 64 times (so 8 times or more up to 512 texels a
    side, 4 at 1024, 2 at 2048)."""
    return max(1, min(64, 4096 // max(h, w)))


def wrapped(i, n, wrap):
    """Texel indices i (any integers) of an axis of n texels under a glTF wrap mode."""
    if wrap == "repeat":
        return np.mod(i, n)
    if wrap == "clamp":
        return np.clip(i, 0, n - 1)
    m = np.mod(i, 2 * n)
    return np.where(m < n, m, 2 * n - 1 - m)


def upsample_bilinear(a, factor, wrap):
    """a (H x W) sampled bilinearly as GL does (texel centres at (i + 0.5) / n, the sampler's wrap mode) at the
    centres of a grid factor times finer: (factor H) x (factor W)."""
    h, w = a.shape

    def axis(n):
        x = (np.arange(n * factor) + 0.5) / factor - 0.5
        i0 = np.floor(x).astype(np.int64)
        return wrapped(i0, n, wrap), wrapped(i0 + 1, n, wrap), x - i0

    y0, y1, fy = axis(h)
    x0, x1, fx = axis(w)
    a = np.asarray(a, dtype=np.float64)
    top = a[y0][:, x0] * (1 - fx) + a[y0][:, x1] * fx
    bottom = a[y1][:, x0] * (1 - fx) + a[y1][:, x1] * fx
    return top * (1 - fy)[:, None] + bottom * fy[:, None]


def alpha_bsdf(mi, info, textures, b, text):
    """glTF alpha as photongi defines it (alpha = baseColorFactor.a x baseColorTexture.a; COLOR_0 alpha is refused
    in build()), wrapping the material's BSDF b in Mitsuba's `mask` (opacity = alpha: with probability alpha the
    surface's BSDF, else a null event, the ray passing straight through, also for shadow rays; so it needs the
    volpath integrator, see main()):
    - OPAQUE: alpha ignored, b as it is.
    - BLEND: mask(opacity = alpha): the surface is there with probability alpha (stochastic transmission). The
      alpha texture is read with the base colour texture's sampler (bilinear or nearest, wrap mode; no mipmaps).
    - MASK: the surface exists where alpha >= alphaCutoff and is not there at all elsewhere: mask with a binary
      opacity. For a NEAREST-sampled texture (magFilter NEAREST) the texels are thresholded: exact. For a bilinear
      one the alpha is upsampled bilinearly (upsample_bilinear(): GL's texel centres, the wrap mode; by
      mask_upsample(): 8 to 64 times per side up to 512 texels a side, 4 at 1024, 2 at 2048) and thresholded,
      read nearest: the cut follows the bilinear alpha's iso-line to that fraction of a texel (staircased). No
      texture: the surface is there (alpha >= cutoff) or dropped (returns None). No mipmaps (as for the colour).
    Returns (BSDF or None, text, description for the JSON)."""
    mode = info["alpha_mode"]
    if mode == "OPAQUE":
        return b, text, {}
    if max(info["emission"]) > 0.0:
        sys.exit("emission on a material with alphaMode MASK or BLEND is not mapped")
    factor = info["alpha"]
    desc = {"alpha_mode": mode, "alpha_factor": factor}

    def bitmap(arr, sampler, nearest):
        return {"type": "bitmap", "raw": True, "bitmap": mi.Bitmap(np.ascontiguousarray(arr, np.float32)[:, :, None]),
                "filter_type": "nearest" if nearest else "bilinear", "wrap_mode": sampler["wrap"]}

    tex = info.get("base_texture")
    alpha = smp = None
    if tex is not None:
        alpha, smp, _ = textures.alpha(tex["index"])
        alpha = alpha.astype(np.float64) * factor
        if alpha.min() == alpha.max():
            alpha, factor = None, float(alpha.min())
    if mode == "BLEND":
        if alpha is None:
            if factor >= 1.0:
                return b, text, {**desc, "mitsuba": "opaque (alpha 1)"}
            opacity, how = factor, f"mask(opacity={factor:g}"
        else:
            if alpha.min() >= 1.0:
                return b, text, {**desc, "mitsuba": "opaque (alpha 1 everywhere)"}
            opacity = bitmap(alpha, smp, smp["nearest"])
            how = f"mask(opacity=alpha texture, {'nearest' if smp['nearest'] else 'bilinear'}"
        desc["mitsuba"] = "mask(opacity = alpha), volpath: stochastic transmission"
        return {"type": "mask", "opacity": opacity, "bsdf": b}, how + ", " + text + ")", desc
    cutoff = info["alpha_cutoff"]
    desc["alpha_cutoff"] = cutoff
    if alpha is None:
        if factor >= cutoff:
            return b, text, {**desc, "mitsuba": "opaque (alpha >= cutoff)"}
        return None, "dropped (alpha < cutoff)", {**desc, "mitsuba": "dropped (alpha < cutoff everywhere)"}
    if smp["nearest"]:
        binary, how = alpha >= cutoff, "nearest texels thresholded (exact)"
    else:
        factor = mask_upsample(*alpha.shape)
        binary = upsample_bilinear(alpha, factor, smp["wrap"]) >= cutoff
        how = f"bilinear alpha upsampled {factor}x and thresholded, read nearest"
    if binary.all():
        return b, text, {**desc, "mitsuba": "opaque (alpha >= cutoff everywhere)"}
    if not binary.any():
        return None, "dropped (alpha < cutoff)", {**desc, "mitsuba": "dropped (alpha < cutoff everywhere)"}
    desc["mitsuba"] = f"mask(binary opacity: {how}), volpath"
    desc["coverage"] = float(binary.mean())
    return ({"type": "mask", "opacity": bitmap(binary, smp, True), "bsdf": b},
            f"mask(alpha >= {cutoff:g}: {how}, " + text + ")", desc)


def build(mi, args, tmp):
    g, buffers = load_gltf(args.scene)
    args.alpha_masks = False
    materials = [material_info(m) for m in g.get("materials", [])]
    textures = Textures(g, buffers)
    if args.no_normalmap:
        for info in materials:
            info.pop("normal_texture", None)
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
            mat_index = prim.get("material")
            info = materials[mat_index] if mat_index is not None else material_info({})
            textured = [info[t] for t in ("base_texture", "mr_texture", "normal_texture") if t in info]
            uv = None
            if textured:
                sets = {t["texCoord"] for t in textured}
                if len(sets) != 1:
                    sys.exit("textures on different TEXCOORD sets are not mapped")
                name = f"TEXCOORD_{sets.pop()}"
                if name not in prim["attributes"]:
                    sys.exit(f"a textured material on a primitive without {name}")
                uv = accessor(g, buffers, prim["attributes"][name]).astype(np.float64)
            if "NORMAL" in prim.get("attributes", {}):
                nrm = accessor(g, buffers, prim["attributes"]["NORMAL"]).astype(np.float64)
                nrm = nrm @ np.linalg.inv(m[:3, :3])
                nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-30)
            else:
                # Flat: split vertices per triangle, normals from the winding.
                p, flat = p[idx.reshape(-1)], idx.reshape(-1)
                idx = np.arange(idx.size).reshape(-1, 3)
                uv = uv[flat] if uv is not None else None
                t = p.reshape(-1, 3, 3)
                fn = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
                fn /= np.linalg.norm(fn, axis=1, keepdims=True)
                nrm = np.repeat(fn, 3, axis=0)
            if info["alpha_mode"] != "OPAQUE" and "COLOR_0" in prim["attributes"]:
                colour = accessor(g, buffers, prim["attributes"]["COLOR_0"])
                if colour.shape[1] == 4 and np.any(np.asarray(colour, np.float64)[:, 3] < 1.0):
                    sys.exit("COLOR_0 alpha below 1 under alphaMode MASK or BLEND is not mapped")
            ply = os.path.join(tmp, f"shape{k}_{j}.ply")
            write_ply(ply, p, nrm, idx, uv)
            if textured:
                b, desc, tex_desc = textured_bsdf(mi, info, textures, args)
            else:
                (b, desc), tex_desc = bsdf(mi, info, args.tint_glass), {}
            b, desc, alpha_desc = alpha_bsdf(mi, info, textures, b, desc)
            name = g["materials"][mat_index].get("name", str(mat_index)) if mat_index is not None else "default"
            mapping[name] = {**info, **tex_desc, **alpha_desc, "mitsuba": desc}
            if b is None:
                continue
            if b["type"] == "mask":
                args.alpha_masks = True
            shape = {"type": "ply", "filename": ply, "bsdf": b}
            if max(info["emission"]) > 0.0:
                shape["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": info["emission"]}}
            scene[f"shape{k}_{j}"] = shape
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
    for k, sun in enumerate(args.sun):
        # As photongi's --sun: DX,DY,DZ:ILLUMINANCE[:R,G,B], the direction the light travels, lux read as W/m2.
        parts = sun.split(":")
        d = np.array([float(x) for x in parts[0].split(",")])
        c = np.array([float(x) for x in parts[2].split(",")]) if len(parts) > 2 else np.ones(3)
        scene[f"sun{k}"] = {"type": "directional", "direction": (d / np.linalg.norm(d)).tolist(),
                            "irradiance": {"type": "rgb", "value": (c * float(parts[1])).tolist()}}
    return scene, mapping


def render(mi, scene_dict, integrator, spp, seed, stats=None):
    """The image (H x W x channels) of spp samples per pixel, in passes of 64 (seeds seed x 1000 + pass). A pixel
    of a pass that is not finite (a NaN sample from a corner case inside Mitsuba, which warns "Invalid sample
    value": seen once in 1.3e8 samples of AlphaTest at max depth 12 under volpath) is left out of that pixel's mean
    (its other passes average); stats["dropped"] counts them (the JSON's non_finite_pixel_passes_dropped)."""
    scene_dict = dict(scene_dict)
    scene_dict["integrator"] = integrator
    scene = mi.load_dict(scene_dict)
    # Several passes of fewer samples: the LLVM backend's per-pass memory stays small.
    passes = max(1, spp // 64)
    acc = count = None
    for k in range(passes):
        img = np.array(mi.render(scene, spp=spp // passes, seed=seed * 1000 + k))
        finite = np.isfinite(img).all(axis=2, keepdims=True)
        img = np.where(finite, img, np.zeros((), img.dtype))
        acc = img if acc is None else acc + img
        count = finite.astype(np.int64) if count is None else count + finite
    if stats is not None:
        stats["dropped"] = int(np.count_nonzero(count < passes))
    if count.min() == passes:
        return acc / passes
    return acc / np.maximum(count, 1).astype(acc.dtype)


def self_test(mi, keep=None, photongi=None):
    """The texture, normal-map and alpha conventions, checked on test quads (a 2 x 2 m square, local x right, y up,
    normal +z, glTF uv u = (x + 1) / 2, v = (1 - y) / 2: uv (0, 0) at its top-left corner, v down, as glTF lays
    images out) written as glTF files and mapped by build() like any scene, seen along their normal from 4 m with a
    10 degree field of view (8 x 8 pixels: the quad's middle 0.7 x 0.7 m; each image quadrant one texel of a 2 x 2
    texture):
    1. uv origin: a 2 x 2 base colour texture (red, green / blue, white, top row first, nearest) under a uniform sky:
       each image quadrant must show its texel's colour (Mitsuba's bitmap puts uv (0, 0) at the image's top-left,
       as glTF does).
    2. the normal map's frame: one texel tilted 30 degrees toward +T (the tangent: increasing u) or +B (the
       bitangent: decreasing v, up the image; glTF's green channel), on a quad turned by a generic rotation (a
       frame taken in world space instead of the surface's would show), the BSDF replaced by a white Lambertian,
       a sun of irradiance pi 45 degrees off the normal toward +T, +B, -T or -B: the radiance is max(0, n . L)
       with n = normalize(x T + y B + z N) for gltf_normalmap, and (the texel's y with the wrong sign) the
       "green flipped" value otherwise. Three uv layouts: glTF's (T = +x, B = +y), u mirrored (u = 1 - u: T = -x,
       B = +y) and v mirrored (v = 1 - v: T = +x, B = -y; TANGENT.w = -1 in both mirrored ones). Mitsuba's own
       normalmap gives its bitangent n x T (right only in the unmirrored layout) times its shadow-terminator factor,
       G1 of L against N with alpha^2 = tan^2(tilt) / 8 (0.9899 here): checked as such.
    3. alpha (base colour texture RGB black, so that only what is seen through counts, under a sky of radiance 1;
       BSDF replaced by a black Lambertian): MASK, nearest, texel alphas 0, 255 / 100, 200 (cutoff 0.5): the
       holes show the sky (1), the rest 0; BLEND, the same texture: 1 - alpha per quadrant; MASK bilinear: a 2 x 1
       texture, alpha 0 and 255, cutoff 0.25: the surface where u >= 0.375 (bilinear; nearest would cut at 0.5):
       image mean 1/7; BLEND shadow: a white quad of alpha 0.25 (baseColorFactor) 1 m in front of a white opaque
       one, a sun of irradiance pi along the view: 0.25 x 1 + 0.75 x (0.75 x 1) = 0.8125 (volpath; Mitsuba's path
       integrator gives 0.25, its shadow rays stopping at the quad: printed for contrast).
    With photongi=BIN, every case is also rendered by photongi (`render --gather none --aa 16`: direct light, and
    `reference --max-depth 2 --spp 64`, 512 for BLEND) with the glTF material as it is (no Lambertian
    replacement), and compared with Mitsuba's render of the same file and material mapping (volpath, 64 spp, 4096
    for BLEND; see compare_pg()). With keep=DIR the quads' glTF
    files stay in DIR (one per case). Prints one line per case and exits non-zero if one is off (Mitsuba: 2e-3
    from the expected value, 1e-2 for the stochastic BLEND ones; photongi: 2% + 0.01 from Mitsuba)."""
    from PIL import Image
    import io
    import subprocess

    def png(texels):
        b = io.BytesIO()
        Image.fromarray(np.asarray(texels, dtype=np.uint8)).save(b, format="PNG")
        return "data:image/png;base64," + base64.b64encode(b.getvalue()).decode()

    def write_quads(path, quads, rotation=(0.0, 0.0, 0.0, 1.0)):
        """quads: dicts with z, half (half the side), mirrored (None, "u" or "v"), material (glTF JSON), base and
        normal (texel arrays or None) and sampler (glTF sampler JSON). One mesh, one node turned by rotation."""
        blob, views, accessors, prims, images, textures, samplers, materials = b"", [], [], [], [], [], [], []

        def add(data, comp, count, kind):
            nonlocal blob
            views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)})
            blob += data + b"\0" * (-len(data) % 4)
            accessors.append({"bufferView": len(views) - 1, "componentType": comp, "count": count, "type": kind})
            return len(accessors) - 1

        for q in quads:
            h = q.get("half", 1.0)
            p = np.array([[-h, -h, q.get("z", 0.0)], [h, -h, q.get("z", 0.0)], [h, h, q.get("z", 0.0)],
                          [-h, h, q.get("z", 0.0)]], np.float32)
            n = np.array([[0, 0, 1]] * 4, np.float32)
            uv = np.stack([(p[:, 0] / h + 1) / 2, (1 - p[:, 1] / h) / 2], 1).astype(np.float32)
            if q.get("mirrored") == "u":
                uv[:, 0] = 1 - uv[:, 0]
            if q.get("mirrored") == "v":
                uv[:, 1] = 1 - uv[:, 1]
            attrs = {"POSITION": add(p.tobytes(), 5126, 4, "VEC3"), "NORMAL": add(n.tobytes(), 5126, 4, "VEC3"),
                     "TEXCOORD_0": add(uv.tobytes(), 5126, 4, "VEC2")}
            accessors[attrs["POSITION"]].update(min=p.min(0).tolist(), max=p.max(0).tolist())
            idx = add(np.array([0, 1, 2, 0, 2, 3], np.uint16).tobytes(), 5123, 6, "SCALAR")
            mat = json.loads(json.dumps(q.get("material", {})))
            mat.setdefault("pbrMetallicRoughness", {}).update(metallicFactor=0.0, roughnessFactor=1.0)
            for key, slot in (("base", None), ("normal", "normalTexture")):
                if q.get(key) is None:
                    continue
                images.append({"uri": png(q[key])})
                samplers.append(q.get("sampler", {"magFilter": 9728, "minFilter": 9728}))
                textures.append({"source": len(images) - 1, "sampler": len(samplers) - 1})
                if slot is None:
                    mat["pbrMetallicRoughness"]["baseColorTexture"] = {"index": len(textures) - 1}
                else:
                    mat[slot] = {"index": len(textures) - 1}
            materials.append(mat)
            prims.append({"attributes": attrs, "indices": idx, "material": len(materials) - 1})
        g = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
             "nodes": [{"mesh": 0, "rotation": [float(x) for x in rotation]}], "meshes": [{"primitives": prims}],
             "materials": materials, "accessors": accessors, "bufferViews": views,
             "buffers": [{"byteLength": len(blob),
                          "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}]}
        if images:
            g.update(images=images, textures=textures, samplers=samplers)
        with open(path, "w") as f:
            json.dump(g, f)

    def options(path, eye, **kw):
        a = argparse.Namespace(scene=path, override=[], tint_glass=True, no_normalmap=False,
                               normalmap_flip_green=False, normalmap_flip_red=False, normalmap_plugin="gltf",
                               normalmap_horizon="geometric", eye=[float(x) for x in eye], target=[0.0, 0.0, 0.0],
                               fov=10.0, width=8, height=8, spp=4, seed=0, env=None, sky=None, sun=[])
        for k, v in kw.items():
            setattr(a, k, v)
        return a

    def lambert(b, reflectance):
        """b with its innermost BSDF (inside mask and normal-map adapters) a two-sided Lambertian."""
        if b["type"] in ("mask", "gltf_normalmap", "normalmap"):
            return {**b, "bsdf": lambert(b["bsdf"], reflectance)}
        return {"type": "twosided", "b": {"type": "diffuse", "reflectance": {"type": "rgb", "value": reflectance}}}

    def mitsuba(path, eye, sun=None, sky=None, replace=None, integrator="volpath", spp=4, plugin="gltf"):
        """The 8 x 8 image (RGB) of build()'s scene of path."""
        scene, _ = build(mi, options(path, eye, sun=[sun] if sun else [], sky=sky, normalmap_plugin=plugin), tmp)
        if replace is not None:
            for k in scene:
                if k.startswith("shape"):
                    scene[k]["bsdf"] = lambert(scene[k]["bsdf"], replace)
        integ = {"type": integrator} if integrator == "direct" else {"type": integrator, "max_depth": 2}
        return render(mi, scene, integ, spp, 0)[:, :, :3]

    runs = {"n": 0}

    def pg(path, eye, sun=None, sky=None, spp=64):
        """photongi's `render` (direct light) and `reference` (path traced, max depth 2) images of path."""
        out = []
        for cmd in ("render", "reference"):
            exr = os.path.join(tmp, f"photongi-{cmd}.exr")
            argv = [photongi, cmd, path, "-o", exr, "--width", "8", "--height", "8",
                    "--eye=" + ",".join(f"{x:.9g}" for x in eye), "--target=0,0,0", "--fov", "10"]
            argv += [f"--sun={sun}"] if sun else []
            argv += ["--sky=" + ",".join(f"{x:g}" for x in sky)] if sky else []
            argv += ["--gather", "none", "--aa", "16"] if cmd == "render" else ["--spp", str(spp), "--max-depth", "2"]
            r = subprocess.run(argv, capture_output=True, text=True)
            if r.returncode != 0:
                sys.exit(f"photongi failed: {' '.join(argv)}\n{r.stderr}")
            out.append(np.array(dict(mi.Bitmap(exr).split())["<root>"], dtype=np.float64)[:, :, :3])
            runs["n"] += 1
        return out

    quadrants = (("top-left", (slice(0, 4), slice(0, 4))), ("top-right", (slice(0, 4), slice(4, 8))),
                 ("bottom-left", (slice(4, 8), slice(0, 4))), ("bottom-right", (slice(4, 8), slice(4, 8))))
    centre = (slice(2, 6), slice(2, 6))
    failed = []
    pg_worst = {"render": 0.0, "reference": 0.0}

    def compare_pg(label, path, eye, regions, sun=None, sky=None, scalar=True, stochastic=False):
        """photongi against Mitsuba (the glTF material as mapped, volpath) over regions (name, slices). Stochastic
        (BLEND) cases get more samples (Mitsuba 4096 spp, photongi's reference 512) and, for the reference, 3
        standard deviations of a coin of probability 1/2 per sample on top of the tolerance."""
        if photongi is None:
            return
        ref = mitsuba(path, eye, sun=sun, sky=sky, spp=4096 if stochastic else 64)
        spp = 512 if stochastic else 64
        images = dict(zip(("render", "reference"), pg(path, eye, sun=sun, sky=sky, spp=spp)))
        parts = []
        for rname, sl in regions:
            m = ref[sl].reshape(-1, 3).mean(0)
            for kind, img in images.items():
                v = img[sl].reshape(-1, 3).mean(0)
                pixels = img[sl].reshape(-1, 3).shape[0]
                noise = 3.0 * np.sqrt(0.25 / (pixels * spp)) if stochastic and kind == "reference" else 0.0
                err = float(np.max(np.abs(v - m) / (0.02 * np.abs(m) + 0.01 + noise)))
                pg_worst[kind] = max(pg_worst[kind], err)
                if err > 1.0:
                    failed.append(f"photongi {kind}: {label} {rname}")
            fmt = (lambda c: f"{c.mean():.4f}") if scalar else (lambda c: "(" + ", ".join(f"{x:.3f}" for x in c) + ")")
            parts.append(f"{rname}: Mitsuba {fmt(m)} photongi render {fmt(images['render'][sl].reshape(-1, 3).mean(0))}"
                         f" reference {fmt(images['reference'][sl].reshape(-1, 3).mean(0))}")
        ok = not any(f.endswith(f"{label} {r}") for f in failed for r, _ in regions)
        print(f"  photongi, {label}: " + "; ".join(parts) + (" ok" if ok else " WRONG"))

    with tempfile.TemporaryDirectory() as tmp_dir:
        tmp = keep or tmp_dir
        os.makedirs(tmp, exist_ok=True)

        # 1. uv origin.
        path = os.path.join(tmp, "uv-origin.gltf")
        write_quads(path, [{"base": [[[255, 0, 0], [0, 255, 0]], [[0, 0, 255], [255, 255, 255]]]}])
        img = mitsuba(path, [0, 0, 4], sky=[1.0, 1.0, 1.0], spp=16, integrator="path")
        for (name, sl), colour in zip(quadrants, ([1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1])):
            c = img[sl].reshape(-1, 3).mean(0)
            ok = int(np.argmax(c)) == int(np.argmax(colour)) and (min(colour) == 0) == (c.min() < 0.2 * c.max())
            failed += [] if ok else [f"uv origin {name}"]
            print(f"uv origin: image {name}: ({', '.join(f'{x:.3f}' for x in c)}) (texel {colour}) "
                  f"{'ok' if ok else 'WRONG'}")
        compare_pg("uv origin", path, [0, 0, 4], quadrants, sky=[1.0, 1.0, 1.0], scalar=False)

        # 2. The normal map's frame.
        q = np.array([0.3, -0.5, 0.2, 0.8]) / np.linalg.norm([0.3, -0.5, 0.2, 0.8])
        r = node_matrix({"rotation": q.tolist()})[:3, :3]
        x, y, n = r[:, 0], r[:, 1], r[:, 2]
        tilt = np.radians(30.0)
        for layout, (tangent, bitangent) in (("glTF uv", (x, y)), ("u mirrored", (-x, y)), ("v mirrored", (x, -y))):
            for tname, d in (("+T", [np.sin(tilt), 0, np.cos(tilt)]), ("+B", [0, np.sin(tilt), np.cos(tilt)])):
                texel = np.round((np.array(d) + 1) / 2 * 255)
                m = 2 * texel / 255 - 1
                m /= np.linalg.norm(m)
                path = os.path.join(tmp, f"normal-{layout.split()[0].replace('glTF', 'gltf')}-{tname[1]}.gltf")
                write_quads(path, [{"normal": [[texel.astype(np.uint8)]], "mirrored": layout.split()[0]
                                    if layout != "glTF uv" else None}], rotation=q)
                nm = m[0] * tangent + m[1] * bitangent + m[2] * n
                flipped = m[0] * tangent - m[1] * bitangent + m[2] * n
                nm_mitsuba = m[0] * tangent + m[1] * np.cross(n, tangent) + m[2] * n
                regions = []
                for lname in ("+T", "+B", "-T", "-B"):
                    towards = {"+T": tangent, "+B": bitangent, "-T": -tangent, "-B": -bitangent}[lname]
                    light = (n + towards) / np.linalg.norm(n + towards)
                    sun = ",".join(f"{c:.9g}" for c in -light) + f":{np.pi:.9g}"
                    expect, expect_flipped = max(0.0, float(nm @ light)), max(0.0, float(flipped @ light))
                    cos_n = float(n @ light)
                    a2 = min((m[0] ** 2 + m[1] ** 2) / m[2] ** 2 / 8.0, 1.0)  # tan^2 of the texel's tilt / 8
                    g1 = 2.0 / (1.0 + np.sqrt(1.0 + a2 * (1.0 - cos_n ** 2) / cos_n ** 2))
                    expect_mitsuba = max(0.0, float(nm_mitsuba @ light)) * g1
                    got = {p: float(np.mean(mitsuba(path, 4 * n, sun=sun, replace=[1.0, 1.0, 1.0], plugin=p,
                                                    integrator="direct")[centre]))
                           for p in ("gltf", "mitsuba")}
                    ok = abs(got["gltf"] - expect) < 2e-3 and abs(got["mitsuba"] - expect_mitsuba) < 2e-3
                    failed += [] if ok else [f"normal map {layout} {tname} sun {lname}"]
                    print(f"normal map, {layout}: texel toward {tname} {texel.astype(int).tolist()}, sun toward "
                          f"{lname}: max(0, n.L) {expect:.4f} (green flipped: {expect_flipped:.4f}), "
                          f"gltf_normalmap {got['gltf']:.4f}, Mitsuba normalmap {got['mitsuba']:.4f} "
                          f"(expected {expect_mitsuba:.4f}{'' if layout == 'glTF uv' else ': its frame is mirrored'})"
                          f" {'ok' if ok else 'WRONG'}")
                    if photongi is not None:
                        compare_pg(f"normal map {layout} texel {tname} sun {lname}", path, 4 * n, [("centre", centre)],
                                   sun=sun)

        # 3. Alpha.
        black = [0, 0, 0]
        tex = [[black + [0], black + [255]], [black + [100], black + [200]]]
        sky = [1.0, 1.0, 1.0]
        for mode, expect in (("MASK", [1.0, 0.0, 1.0, 0.0]), ("BLEND", [1.0, 0.0, 1 - 100 / 255, 1 - 200 / 255])):
            path = os.path.join(tmp, f"alpha-{mode.lower()}-nearest.gltf")
            write_quads(path, [{"base": tex, "material": {"alphaMode": mode, "alphaCutoff": 0.5}}])
            img = mitsuba(path, [0, 0, 4], sky=sky, replace=[0.0, 0.0, 0.0], spp=256 if mode == "BLEND" else 16)
            for (name, sl), e in zip(quadrants, expect):
                v = float(img[sl].mean())
                ok = abs(v - e) < (1e-2 if mode == "BLEND" else 2e-3)
                failed += [] if ok else [f"alpha {mode} {name}"]
                print(f"alpha {mode} (nearest, cutoff 0.5): image {name} {v:.4f} (expected {e:.4f}) "
                      f"{'ok' if ok else 'WRONG'}")
            compare_pg(f"alpha {mode} nearest", path, [0, 0, 4], quadrants, sky=sky, stochastic=mode == "BLEND")
        path = os.path.join(tmp, "alpha-mask-bilinear.gltf")
        write_quads(path, [{"base": [[black + [0], black + [255]]], "material": {"alphaMode": "MASK", "alphaCutoff": 0.25},
                            "sampler": {"magFilter": 9729, "minFilter": 9729, "wrapS": 33071, "wrapT": 33071}}])
        v = float(mitsuba(path, [0, 0, 4], sky=sky, replace=[0.0, 0.0, 0.0], spp=64).mean())
        # The image spans u in [0.5 -+ 0.35 / 2] (4 tan 5 degrees = 0.3500 m of the 2 m quad each way).
        half_u = 4.0 * np.tan(np.radians(5.0)) / 2.0
        e = (0.375 - (0.5 - half_u)) / (2.0 * half_u)
        ok = abs(v - e) < 1e-2
        failed += [] if ok else ["alpha MASK bilinear"]
        print(f"alpha MASK (bilinear, alpha 0 | 255, cutoff 0.25): image mean {v:.4f} (expected {e:.4f}, surface "
              f"where u >= 0.375; nearest would give 0.5000) {'ok' if ok else 'WRONG'}")
        compare_pg("alpha MASK bilinear", path, [0, 0, 4], [("image", (slice(0, 8), slice(0, 8)))], sky=sky)
        path = os.path.join(tmp, "alpha-blend-shadow.gltf")
        write_quads(path, [{"material": {"alphaMode": "BLEND",
                                         "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 0.25]}}},
                           {"z": -1.0, "half": 2.0}])
        sun = f"0,0,-1:{np.pi:.9g}"
        got = {i: float(mitsuba(path, [0, 0, 4], sun=sun, replace=[1.0, 1.0, 1.0], integrator=i, spp=256).mean())
               for i in ("volpath", "path")}
        e = 0.25 + 0.75 * 0.75
        ok = abs(got["volpath"] - e) < 1e-2
        failed += [] if ok else ["alpha BLEND shadow"]
        print(f"alpha BLEND shadow (alpha 0.25 quad in front of an opaque one, sun along the view): "
              f"{got['volpath']:.4f} (expected {e:.4f}; Mitsuba's path integrator: {got['path']:.4f}) "
              f"{'ok' if ok else 'WRONG'}")
        compare_pg("alpha BLEND shadow", path, [0, 0, 4], [("image", (slice(0, 8), slice(0, 8)))], sun=sun,
                   stochastic=True)
    if photongi is not None:
        print(f"photongi: {runs['n']} runs; worst |photongi - Mitsuba| / (2% + 0.01): render "
              f"{pg_worst['render']:.3f}, reference {pg_worst['reference']:.3f}")
    print(f"{len(failed)} failed" + (": " + "; ".join(failed) if failed else ""))
    sys.exit(1 if failed else 0)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", nargs="?")
    ap.add_argument("-o", "--out")
    ap.add_argument("--self-test", action="store_true",
                    help="check the texture, normal-map and alpha conventions on test quads (see self_test()) "
                         "and exit")
    ap.add_argument("--self-test-dir", help="with --self-test: keep the test quads' glTF files in this folder")
    ap.add_argument("--photongi", help="with --self-test: also render every case with this photongi binary and "
                                       "compare it with Mitsuba")
    ap.add_argument("--width", type=int, default=160)
    ap.add_argument("--height", type=int, default=120)
    ap.add_argument("--spp", type=int, default=512)
    ap.add_argument("--max-depth", type=int, default=12)
    ap.add_argument("--integrator", choices=["auto", "path", "volpath", "ptracer"], default="auto",
                    help="auto (default): path, or volpath where a surface has alphaMode MASK or BLEND (Mitsuba's "
                         "path would shadow with every surface and count passes through one as bounces)")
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
    ap.add_argument("--sun", action="append", default=[],
                    help="DX,DY,DZ:ILLUMINANCE[:R,G,B]: a directional light travelling along D (as photongi's --sun)")
    ap.add_argument("--exr-compression", choices=["piz", "zip"], default="piz",
                    help="piz: Mitsuba's writer; zip: written by this script (zlib)")
    ap.add_argument("--normalmap-flip-green", action="store_true",
                    help="negate the normal maps' green (bitangent) component (convention experiments)")
    ap.add_argument("--normalmap-flip-red", action="store_true",
                    help="negate the normal maps' red (tangent) component (convention experiments)")
    ap.add_argument("--normalmap-plugin", choices=["gltf", "mitsuba"], default="gltf",
                    help="gltf: this script's gltf_normalmap (glTF's normal mapping); mitsuba: Mitsuba's normalmap "
                         "(the same frame, times its shadow-terminator factor)")
    ap.add_argument("--normalmap-horizon", choices=["geometric", "shading"], default="geometric",
                    help="gltf_normalmap's visibility test: geometric (photongi's path tracer's: BSDF samples go on "
                         "below the surface, through it; light only from above the geometric surface) or shading "
                         "(Mitsuba's normalmap's: wi, wo above both the unperturbed and the mapped normal)")
    ap.add_argument("--no-normalmap", action="store_true",
                    help="ignore normalTexture (for contrast)")
    ap.add_argument("--json")
    args = ap.parse_args()
    if args.self_test:
        import mitsuba as mi
        mi.set_variant(args.variant)
        register_gltf_normalmap(mi)
        self_test(mi, args.self_test_dir, args.photongi)
    if args.scene is None or args.out is None:
        ap.error("SCENE and -o are required (except with --self-test)")
    if args.sky is not None and len(args.sky) != 3:
        sys.exit("--sky takes R,G,B")
    if args.sky is not None and args.env:
        sys.exit("give --env or --sky, not both (a Mitsuba scene takes one environment emitter)")

    import mitsuba as mi
    mi.set_variant(args.variant)
    register_gltf_normalmap(mi, args.normalmap_horizon)
    with tempfile.TemporaryDirectory() as tmp:
        scene, mapping = build(mi, args, tmp)
        if args.integrator == "auto":
            args.integrator = "volpath" if args.alpha_masks else "path"
        elif args.alpha_masks and args.integrator != "volpath":
            sys.exit(f"alphaMode MASK or BLEND needs --integrator volpath (or auto): {args.integrator}'s shadow "
                     "rays take every surface as opaque")
        t = time.time()
        integ = {"type": args.integrator, "max_depth": args.max_depth}
        stats = {}
        img = render(mi, scene, integ, args.spp, args.seed, stats)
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
              "time_render_s": round(elapsed, 3), "materials": mapping, "argv": sys.argv[1:]}
    if stats["dropped"]:
        report["non_finite_pixel_passes_dropped"] = stats["dropped"]
        print(f"{stats['dropped']} pixel(s) of a 64-sample pass were not finite: left out of their pixel's mean",
              file=sys.stderr)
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
    if args.sun:
        report["sun"] = {"lights": args.sun,
                         "mitsuba": "directional(direction=D normalised, irradiance=ILLUMINANCE x RGB)"}
    if args.eye:
        report["camera"] = {"eye": args.eye, "target": args.target, "up": [0, 1, 0], "fov_y_deg": args.fov}
    report["exr_compression"] = args.exr_compression
    print(json.dumps({k: report[k] for k in ("out", "integrator", "max_depth", "spp", "mean_luminance",
                                             "time_render_s")}))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
