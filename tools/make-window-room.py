#!/usr/bin/env python3
"""Writes tests/data/scenes/WindowRoom/WindowRoom.gltf: a 4 x 2.5 x 4 m room whose east wall (x = +2) has a
1.5 x 1 m window, lit only by a sun shining in through it, with a red block on the floor and a camera inside.
An interior lit through an opening: most of what the camera sees is indirect light. CC0 (made for photongi).
Usage: tools/make-window-room.py (no arguments; rewrites the file)."""
import base64
import json
import math
import os
import struct
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from gltf_writer import look_at_quaternion  # noqa: E402

W, H, D = 4.0, 2.5, 4.0  # x, y, z extent; the room spans x, z in [-2, 2], y in [0, 2.5]
WINDOW_Y = (1.0, 2.0)
WINDOW_Z = (-0.75, 0.75)
SUN = (-1.0, -0.8, 0.25)  # direction the light travels
SUN_LUX = 5.0


def quad(a, b, c, d, normal):
    """Two triangles a b c, a c d (counter-clockwise seen from the side `normal` points to)."""
    return [a, b, c, d], normal


def room_quads():
    x0, x1, z0, z1 = -W / 2, W / 2, -D / 2, D / 2
    quads = [
        ("floor", quad((x0, 0, z1), (x1, 0, z1), (x1, 0, z0), (x0, 0, z0), (0, 1, 0))),
        ("walls", quad((x0, H, z0), (x1, H, z0), (x1, H, z1), (x0, H, z1), (0, -1, 0))),  # ceiling
        ("walls", quad((x0, 0, z0), (x1, 0, z0), (x1, H, z0), (x0, H, z0), (0, 0, 1))),  # north
        ("walls", quad((x1, 0, z1), (x0, 0, z1), (x0, H, z1), (x1, H, z1), (0, 0, -1))),  # south
        ("walls", quad((x0, 0, z1), (x0, 0, z0), (x0, H, z0), (x0, H, z1), (1, 0, 0))),  # west
    ]
    # The east wall around its window: below, above, and either side.
    (wy0, wy1), (wz0, wz1) = WINDOW_Y, WINDOW_Z
    for (ya, yb, za, zb) in [(0, wy0, z0, z1), (wy1, H, z0, z1), (wy0, wy1, z0, wz0), (wy0, wy1, wz1, z1)]:
        quads.append(("walls", quad((x1, ya, za), (x1, ya, zb), (x1, yb, zb), (x1, yb, za), (-1, 0, 0))))
    return quads


def block_quads(cx, cz, sx, sy, sz):
    """An axis-aligned box on the floor, outward normals."""
    x0, x1, z0, z1 = cx - sx / 2, cx + sx / 2, cz - sz / 2, cz + sz / 2
    return [
        quad((x0, sy, z1), (x1, sy, z1), (x1, sy, z0), (x0, sy, z0), (0, 1, 0)),
        quad((x0, 0, z1), (x1, 0, z1), (x1, sy, z1), (x0, sy, z1), (0, 0, 1)),
        quad((x1, 0, z0), (x0, 0, z0), (x0, sy, z0), (x1, sy, z0), (0, 0, -1)),
        quad((x1, 0, z1), (x1, 0, z0), (x1, sy, z0), (x1, sy, z1), (1, 0, 0)),
        quad((x0, 0, z0), (x0, 0, z1), (x0, sy, z1), (x0, sy, z0), (-1, 0, 0)),
    ]


def main():
    groups = {"floor": [], "walls": [], "block": []}
    for name, q in room_quads():
        groups[name].append(q)
    groups["block"] = block_quads(-0.9, -0.6, 0.8, 0.9, 0.8)
    materials = [
        {"name": "floor", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.45, 0.4, 1], "metallicFactor": 0,
                                                   "roughnessFactor": 1}},
        {"name": "walls", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1], "metallicFactor": 0,
                                                   "roughnessFactor": 1}},
        {"name": "block", "pbrMetallicRoughness": {"baseColorFactor": [0.7, 0.12, 0.1, 1], "metallicFactor": 0,
                                                   "roughnessFactor": 1}},
    ]
    blob = b""
    views, accessors, meshes, nodes = [], [], [], []
    for mi, name in enumerate(["floor", "walls", "block"]):
        positions, normals, indices = [], [], []
        for corners, n in groups[name]:
            base = len(positions)
            positions += corners
            normals += [n] * 4
            indices += [base, base + 1, base + 2, base, base + 2, base + 3]
        attrs = {}
        for key, data in [("POSITION", positions), ("NORMAL", normals)]:
            raw = b"".join(struct.pack("<3f", *map(float, p)) for p in data)
            views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(raw)})
            blob += raw
            acc = {"bufferView": len(views) - 1, "componentType": 5126, "count": len(data), "type": "VEC3"}
            if key == "POSITION":
                acc["min"] = [min(p[k] for p in data) for k in range(3)]
                acc["max"] = [max(p[k] for p in data) for k in range(3)]
            accessors.append(acc)
            attrs[key] = len(accessors) - 1
        raw = b"".join(struct.pack("<I", i) for i in indices)
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(raw)})
        blob += raw
        accessors.append({"bufferView": len(views) - 1, "componentType": 5125, "count": len(indices),
                          "type": "SCALAR"})
        meshes.append({"name": name, "primitives": [{"attributes": attrs, "indices": len(accessors) - 1,
                                                     "material": mi}]})
        nodes.append({"name": name, "mesh": mi})
    # The sun: a directional light shines along its node's -Z; rotate -Z onto SUN.
    d = [c / math.sqrt(sum(c * c for c in SUN)) for c in SUN]
    a = (0.0, 0.0, -1.0)
    axis = (a[1] * d[2] - a[2] * d[1], a[2] * d[0] - a[0] * d[2], a[0] * d[1] - a[1] * d[0])
    w = 1.0 + sum(x * y for x, y in zip(a, d))
    norm = math.sqrt(sum(c * c for c in axis) + w * w)
    nodes.append({"name": "sun", "rotation": [c / norm for c in axis] + [w / norm],
                  "extensions": {"KHR_lights_punctual": {"light": 0}}})
    # The camera in the south-west corner looking north-east and down at the sunlit floor.
    eye, target = (-1.7, 1.5, 1.8), (0.6, 0.5, -1.0)
    q = look_at_quaternion(eye, target)
    nodes.append({"name": "camera", "camera": 0, "translation": list(eye), "rotation": list(q)})
    gltf = {
        "asset": {"version": "2.0", "generator": "photongi tools/make-window-room.py", "copyright": "CC0-1.0"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [{"name": "sun", "type": "directional",
                                                            "intensity": SUN_LUX}]}},
        "scene": 0,
        "scenes": [{"nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "cameras": [{"name": "inside", "type": "perspective",
                     "perspective": {"yfov": math.radians(65), "aspectRatio": 1.0, "znear": 0.05}}],
        "buffers": [{"byteLength": len(blob),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
        "bufferViews": views,
        "accessors": accessors,
    }
    out = os.path.join(os.path.dirname(__file__), "..", "tests", "data", "scenes", "WindowRoom")
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "WindowRoom.gltf"), "w") as f:
        json.dump(gltf, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
