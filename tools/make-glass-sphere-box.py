#!/usr/bin/env python3
"""Writes tests/data/scenes/CornellBox-GlassSphere/: a 2 m Cornell box (open front) with a solid glass sphere
(IOR 1.5, radius 0.3 m, centre 0.5 m above the floor) lit from 1.4 m above its centre, in two versions of the
same power:

- point.gltf: a KHR_lights_punctual point light of 2 cd (W/sr), power 4 pi x 2 W;
- sphere-light.gltf: instead of it, an emissive sphere of radius 8 cm, its radiance chosen so that its power,
  pi x radiance x area of the tessellated sphere, is the point light's (a convex Lambertian emitter of area A
  has the intensity L A / 4 on average over directions).

Usage: tools/make-glass-sphere-box.py [OUT_DIR]. Plain Python (tools/gltf_writer.py), CC0.
"""
import math
import os
import sys

from gltf_writer import Gltf

LIGHT = (0.0, 1.9, 0.0)
INTENSITY = 2.0
GLASS_CENTRE, GLASS_RADIUS = (0.0, 0.5, 0.0), 0.3
LIGHT_RADIUS = 0.08


def sphere(centre, radius, rings):
    pos, nrm, idx = [], [], []
    segments = 2 * rings
    for i in range(rings + 1):
        theta = math.pi * i / rings
        for j in range(segments + 1):
            phi = 2 * math.pi * j / segments
            n = (math.sin(theta) * math.cos(phi), math.cos(theta), -math.sin(theta) * math.sin(phi))
            nrm.append(n)
            pos.append(tuple(c + radius * x for c, x in zip(centre, n)))
    for i in range(rings):
        for j in range(segments):
            a, b = i * (segments + 1) + j, (i + 1) * (segments + 1) + j
            if i > 0:
                idx += [a, b, a + 1]
            if i < rings - 1:
                idx += [a + 1, b, b + 1]
    return pos, nrm, idx


def area(pos, idx):
    total = 0.0
    for t in range(0, len(idx), 3):
        p0, p1, p2 = (pos[idx[t + k]] for k in range(3))
        u = [p1[k] - p0[k] for k in range(3)]
        v = [p2[k] - p0[k] for k in range(3)]
        c = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
        total += 0.5 * math.sqrt(sum(x * x for x in c))
    return total


def diffuse(name, rgb):
    return {"name": name, "pbrMetallicRoughness": {"baseColorFactor": [*rgb, 1.0], "metallicFactor": 0.0,
                                                   "roughnessFactor": 1.0}}


def scene(point_light):
    g = Gltf("tools/make-glass-sphere-box.py")
    white = g.material(diffuse("white", (0.8, 0.8, 0.8)))
    red = g.material(diffuse("red", (0.8, 0.1, 0.1)))
    green = g.material(diffuse("green", (0.1, 0.8, 0.1)))
    glass = g.material({"name": "glass", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1],
                                                                 "metallicFactor": 0.0, "roughnessFactor": 0.0},
                        "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0},
                                       "KHR_materials_ior": {"ior": 1.5},
                                       "KHR_materials_volume": {"thicknessFactor": 2 * GLASS_RADIUS}}})
    g.cornell_walls(white, red, green)
    g.mesh("glass sphere", *sphere(GLASS_CENTRE, GLASS_RADIUS, 32), glass)
    extensions = ["KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_volume"]
    if point_light:
        g.doc["extensions"] = {"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": INTENSITY}]}}
        g.node({"name": "light", "translation": list(LIGHT), "extensions": {"KHR_lights_punctual": {"light": 0}}})
        extensions.append("KHR_lights_punctual")
    else:
        pos, nrm, idx = sphere(LIGHT, LIGHT_RADIUS, 16)
        radiance = 4.0 * INTENSITY / area(pos, idx)
        strength = math.ceil(radiance)
        emitter = g.material({"name": "light", "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1],
                                                                       "metallicFactor": 0.0},
                              "emissiveFactor": [radiance / strength] * 3,
                              "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": strength}}})
        g.mesh("sphere light", pos, nrm, idx, emitter)
        extensions.append("KHR_materials_emissive_strength")
    g.doc["extensionsUsed"] = extensions
    return g


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "tests", "data",
                                                             "scenes", "CornellBox-GlassSphere")
    os.makedirs(out, exist_ok=True)
    scene(True).write_embedded(os.path.join(out, "point.gltf"))
    scene(False).write_embedded(os.path.join(out, "sphere-light.gltf"))


if __name__ == "__main__":
    main()
