#!/usr/bin/env python3
"""Writes tests/data/scenes/AnimatedCornell/AnimatedCornell.gltf: a 2 m Cornell box (open front: white floor,
ceiling and back wall 0.8, red left and green right walls; all metallic 0, roughness 1) with a white box (0.5 m,
0.7) and a point light of 2 cd under the ceiling, a camera looking in, and three glTF animations of 2 s (LINEAR
keys at 0, 1 and 2 s):

- "both": the light sweeps from left to right across the room while the box slides the other way and turns;
- "light": the light alone (the box stays where "both" starts it);
- "box": the box alone (the light stays at the centre of the sweep).

Everything that moves stays inside the room, so every pose has the same bounds (the walls'). Usage:
tools/make-animated-box.py [OUT_DIR]. Plain Python (tools/gltf_writer.py), CC0 1.0.
"""
import math
import os
import struct
import sys

from gltf_writer import Gltf, look_at_quaternion, quad

LIGHT_Y, LIGHT_INTENSITY = 1.8, 2.0
LIGHT_PATH = [(-0.6, LIGHT_Y, 0.2), (0.0, LIGHT_Y, -0.3), (0.6, LIGHT_Y, 0.2)]
BOX_PATH = [(0.45, 0.25, 0.1), (0.0, 0.25, -0.2), (-0.45, 0.25, 0.1)]
BOX_TURN_DEG = [0.0, 30.0, 60.0]
TIMES = [0.0, 1.0, 2.0]


def diffuse(name, rgb):
    return {"name": name, "pbrMetallicRoughness": {"baseColorFactor": [*rgb, 1.0], "metallicFactor": 0.0,
                                                   "roughnessFactor": 1.0}}


def cube(half):
    """A cube of half-size `half` about the origin: 6 faces of 4 vertices, normals outward."""
    pos, nrm, idx = [], [], []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = [0.0, 0.0, 0.0]
            n[axis] = sign
            u, v = [0.0] * 3, [0.0] * 3
            u[(axis + 1) % 3], v[(axis + 2) % 3] = half, half
            if sign < 0:
                u, v = v, u
            centre = [half * c for c in n]
            corners = [[centre[k] + su * u[k] + sv * v[k] for k in range(3)]
                       for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
            p, i = quad(*corners)
            idx += [len(pos) + k for k in i]
            pos += [tuple(c) for c in p]
            nrm += [tuple(n)] * 4
    return pos, nrm, idx


def y_rotation(deg):
    half = math.radians(deg) / 2
    return (0.0, math.sin(half), 0.0, math.cos(half))


def floats(g, values, kind):
    """A float32 accessor of animation data (SCALAR times with min and max, VEC3 or VEC4 outputs)."""
    flat = [x for v in values for x in (v if isinstance(v, (tuple, list)) else (v,))]
    data = struct.pack(f"<{len(flat)}f", *flat)
    acc = {"bufferView": g.view(data, None), "componentType": 5126, "count": len(values), "type": kind}
    if kind == "SCALAR":
        acc["min"], acc["max"] = [min(flat)], [max(flat)]
    g.doc["accessors"].append(acc)
    return len(g.doc["accessors"]) - 1


def animation(g, name, channels):
    """channels: (node, path, values, kind) with LINEAR keys at TIMES."""
    times = floats(g, TIMES, "SCALAR")
    samplers, targets = [], []
    for node, path, values, kind in channels:
        samplers.append({"input": times, "output": floats(g, values, kind), "interpolation": "LINEAR"})
        targets.append({"sampler": len(samplers) - 1, "target": {"node": node, "path": path}})
    g.doc.setdefault("animations", []).append({"name": name, "samplers": samplers, "channels": targets})


def scene():
    g = Gltf("tools/make-animated-box.py")
    white = g.material(diffuse("white", (0.8, 0.8, 0.8)))
    red = g.material(diffuse("red", (0.8, 0.1, 0.1)))
    green = g.material(diffuse("green", (0.1, 0.8, 0.1)))
    box_white = g.material(diffuse("box", (0.7, 0.7, 0.7)))
    g.cornell_walls(white, red, green)
    pos, nrm, idx = cube(0.25)
    g.mesh("box", pos, nrm, idx, box_white)
    box = len(g.doc["nodes"]) - 1
    g.doc["nodes"][box].update({"translation": list(BOX_PATH[0]), "rotation": list(y_rotation(0.0))})
    g.light({"type": "point", "intensity": LIGHT_INTENSITY, "name": "lamp"},
            {"name": "light", "translation": list(LIGHT_PATH[1])})
    light = len(g.doc["nodes"]) - 1
    eye, target = (0.0, 1.0, 3.4), (0.0, 1.0, 0.0)
    g.doc["cameras"] = [{"type": "perspective", "name": "front",
                         "perspective": {"yfov": math.radians(40.0), "znear": 0.05, "zfar": 20.0,
                                         "aspectRatio": 1.0}}]
    g.node({"name": "camera", "camera": 0, "translation": list(eye),
            "rotation": list(look_at_quaternion(eye, target))})
    box_moves = [(box, "translation", BOX_PATH, "VEC3"),
                 (box, "rotation", [y_rotation(d) for d in BOX_TURN_DEG], "VEC4")]
    light_moves = [(light, "translation", LIGHT_PATH, "VEC3")]
    animation(g, "both", light_moves + box_moves)
    # Nodes an animation does not move keep their rest pose: the box where "both" starts it, the light at the
    # middle of its sweep.
    animation(g, "light", light_moves)
    animation(g, "box", box_moves)
    # Animation data are not vertex data: no bufferView target.
    for view in g.doc["bufferViews"]:
        if view.get("target") is None:
            view.pop("target", None)
    return g


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "tests", "data",
                                                             "scenes", "AnimatedCornell")
    os.makedirs(out, exist_ok=True)
    scene().write_embedded(os.path.join(out, "AnimatedCornell.gltf"))


if __name__ == "__main__":
    main()
