"""A minimal glTF 2.0 writer for the scripts that make the test scenes (tools/make-*.py): float32 VEC3 attributes,
u32 indices, materials, nodes in one scene, one buffer (a .bin beside the .gltf, or a data URI). Position
accessors carry the bounds of the stored float32 values, as glTF requires. Plain Python, CC0 1.0.
"""
import base64
import json
import os
import struct


def quad(a, b, c, d):
    """Two triangles a b c, a c d (counter-clockwise seen from the side the normal points to)."""
    return [a, b, c, d], [0, 1, 2, 0, 2, 3]


class Gltf:
    def __init__(self, generator):
        self.bin = bytearray()
        self.doc = {"asset": {"version": "2.0", "generator": f"photongi {generator}", "copyright": "CC0 1.0"},
                    "scene": 0, "scenes": [{"nodes": []}], "nodes": [], "meshes": [], "materials": [],
                    "accessors": [], "bufferViews": []}

    def view(self, data, target):
        while len(self.bin) % 4:
            self.bin.append(0)
        self.doc["bufferViews"].append({"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data),
                                        "target": target})
        self.bin += data
        return len(self.doc["bufferViews"]) - 1

    def accessor(self, values, kind):
        if kind == "SCALAR":
            data = struct.pack(f"<{len(values)}I", *values)
            self.doc["accessors"].append({"bufferView": self.view(data, 34963), "componentType": 5125,
                                          "count": len(values), "type": "SCALAR"})
        else:
            flat = [x for v in values for x in v]
            data = struct.pack(f"<{len(flat)}f", *flat)
            acc = {"bufferView": self.view(data, 34962), "componentType": 5126, "count": len(values),
                   "type": "VEC3"}
            if kind == "POSITION":
                stored = struct.unpack(f"<{len(flat)}f", data)
                acc["min"] = [min(stored[k::3]) for k in range(3)]
                acc["max"] = [max(stored[k::3]) for k in range(3)]
            self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def material(self, m):
        self.doc["materials"].append(m)
        return len(self.doc["materials"]) - 1

    def mesh(self, name, pos, nrm, idx, material):
        prim = {"attributes": {"POSITION": self.accessor(pos, "POSITION"), "NORMAL": self.accessor(nrm, "NORMAL")},
                "indices": self.accessor(idx, "SCALAR"), "material": material}
        self.doc["meshes"].append({"name": name, "primitives": [prim]})
        self.node({"name": name, "mesh": len(self.doc["meshes"]) - 1})

    def node(self, n):
        self.doc["nodes"].append(n)
        self.doc["scenes"][0]["nodes"].append(len(self.doc["nodes"]) - 1)

    def write_with_bin(self, out, name):
        """out/name.gltf with its buffer in out/name.bin."""
        self.doc["buffers"] = [{"byteLength": len(self.bin), "uri": name + ".bin"}]
        with open(os.path.join(out, name + ".bin"), "wb") as f:
            f.write(bytes(self.bin))
        with open(os.path.join(out, name + ".gltf"), "w") as f:
            json.dump(self.doc, f, indent=1)
            f.write("\n")

    def write_embedded(self, path):
        """One .gltf file, its buffer a data URI."""
        self.doc["buffers"] = [{"byteLength": len(self.bin), "uri": "data:application/octet-stream;base64,"
                                + base64.b64encode(bytes(self.bin)).decode()}]
        with open(path, "w") as f:
            json.dump(self.doc, f, indent=1)


# Additions for textured scenes (tools/make-alpha-scene.py): TEXCOORD_0, images, samplers, textures,
# KHR_lights_punctual lights and a look-at rotation. The methods above are unchanged.

NEAREST, LINEAR = 9728, 9729
REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT = 10497, 33071, 33648


def look_at_quaternion(eye, target):
    """The rotation (x, y, z, w) that turns a glTF camera or light (looking, or shining, along -Z, +Y up) to look
    from eye at target with +Y up: yaw about +Y, then pitch about the rotated X (as tools/make-env-scene.py)."""
    import math
    f = [t - e for t, e in zip(target, eye)]
    f = [c / math.sqrt(sum(x * x for x in f)) for c in f]
    yaw = math.atan2(-f[0], -f[2])
    pitch = math.asin(f[1])
    qy = (0.0, math.sin(yaw / 2), 0.0, math.cos(yaw / 2))
    qx = (math.sin(pitch / 2), 0.0, 0.0, math.cos(pitch / 2))
    return (qy[3] * qx[0] + qy[0] * qx[3] + qy[1] * qx[2] - qy[2] * qx[1],
            qy[3] * qx[1] - qy[0] * qx[2] + qy[1] * qx[3] + qy[2] * qx[0],
            qy[3] * qx[2] + qy[0] * qx[1] - qy[1] * qx[0] + qy[2] * qx[3],
            qy[3] * qx[3] - qy[0] * qx[0] - qy[1] * qx[1] - qy[2] * qx[2])


def _uses(self, extension):
    used = self.doc.setdefault("extensionsUsed", [])
    if extension not in used:
        used.append(extension)


def _accessor_vec2(self, values):
    """A float32 VEC2 accessor (texture coordinates)."""
    flat = [x for v in values for x in v]
    data = struct.pack(f"<{len(flat)}f", *flat)
    self.doc["accessors"].append({"bufferView": self.view(data, 34962), "componentType": 5126,
                                  "count": len(values), "type": "VEC2"})
    return len(self.doc["accessors"]) - 1


def _mesh_uv(self, name, pos, nrm, uv, idx, material):
    """As mesh(), with TEXCOORD_0 = uv."""
    prim = {"attributes": {"POSITION": self.accessor(pos, "POSITION"), "NORMAL": self.accessor(nrm, "NORMAL"),
                           "TEXCOORD_0": self.accessor_vec2(uv)},
            "indices": self.accessor(idx, "SCALAR"), "material": material}
    self.doc["meshes"].append({"name": name, "primitives": [prim]})
    self.node({"name": name, "mesh": len(self.doc["meshes"]) - 1})


def _texture(self, uri, mag_filter=LINEAR, min_filter=LINEAR, wrap_s=REPEAT, wrap_t=REPEAT):
    """An image (by uri: a file beside the .gltf or a data URI) with a sampler of its own; the texture index."""
    self.doc.setdefault("images", []).append({"uri": uri})
    self.doc.setdefault("samplers", []).append({"magFilter": mag_filter, "minFilter": min_filter,
                                                "wrapS": wrap_s, "wrapT": wrap_t})
    self.doc.setdefault("textures", []).append({"source": len(self.doc["images"]) - 1,
                                                "sampler": len(self.doc["samplers"]) - 1})
    return len(self.doc["textures"]) - 1


def _light(self, light, node):
    """A KHR_lights_punctual light (its JSON) on a new root node (node: name, translation, rotation...)."""
    self.uses("KHR_lights_punctual")
    lights = self.doc.setdefault("extensions", {}).setdefault("KHR_lights_punctual", {"lights": []})["lights"]
    lights.append(light)
    self.node({**node, "extensions": {"KHR_lights_punctual": {"light": len(lights) - 1}}})


def _cornell_walls(self, white, red, green):
    """The five walls of a 2 m Cornell box open at the front (x and z in [-1, 1], y in [0, 2]): white floor,
    ceiling and back wall, red left and green right wall (material indices), each a quad facing inward."""
    s = 1.0
    walls = [  # name, corners counter-clockwise seen from inside, normal, material
        ("floor", [(-s, 0, s), (s, 0, s), (s, 0, -s), (-s, 0, -s)], (0, 1, 0), white),
        ("ceiling", [(-s, 2, -s), (s, 2, -s), (s, 2, s), (-s, 2, s)], (0, -1, 0), white),
        ("back", [(-s, 0, -s), (s, 0, -s), (s, 2, -s), (-s, 2, -s)], (0, 0, 1), white),
        ("left", [(-s, 0, s), (-s, 0, -s), (-s, 2, -s), (-s, 2, s)], (1, 0, 0), red),
        ("right", [(s, 0, -s), (s, 0, s), (s, 2, s), (s, 2, -s)], (-1, 0, 0), green),
    ]
    for name, corners, n, m in walls:
        pos, idx = quad(*corners)
        self.mesh(name, pos, [n] * 4, idx, m)


Gltf.uses = _uses
Gltf.cornell_walls = _cornell_walls
Gltf.accessor_vec2 = _accessor_vec2
Gltf.mesh_uv = _mesh_uv
Gltf.texture = _texture
Gltf.light = _light


def png_rgba(rows):
    """The bytes of an 8-bit RGBA PNG (no interlace, filter 0) of rows (top row first) of (r, g, b, a) bytes."""
    import zlib
    h, w = len(rows), len(rows[0])

    def chunk(kind, data):
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    raw = b"".join(b"\0" + bytes(c for px in row for c in px) for row in rows)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">2I5B", w, h, 8, 6, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))
