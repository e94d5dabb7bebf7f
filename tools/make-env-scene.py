#!/usr/bin/env python3
"""Writes tests/data/scenes/EnvSpheres/EnvSpheres.gltf (+ EnvSpheres.bin): a scene lit only by an environment
map (no lights in the file): a 4 x 4 m grey ground plane, a white diffuse sphere, a rough metal sphere and a small
brown box for contact shadows, with one camera. Metres, +Y up:

- ground: y = 0, x and z in [-2, 2]; base 0.5 grey, metallic 0, roughness 1;
- diffuse sphere: radius 0.5 at (-0.7, 0.5, 0); base 0.8, metallic 0, roughness 1;
- metal sphere: radius 0.5 at (0.7, 0.5, 0); base 0.9, metallic 1, roughness 0.35;
- box: 0.4 x 0.6 x 0.4 centred at (0, 0.3, -0.9) (standing on the ground, no bottom face); base (0.6, 0.3, 0.2),
  metallic 0, roughness 1;
- camera "main": at (0, 1.2, 3.2) looking at (0, 0.4, 0), up +Y, yfov 40 degrees, aspect 4:3.

The spheres are UV spheres of 64 x 32 segments with smooth (analytic) normals and fans at the poles (no
degenerate triangles); the box and the ground have flat normals. The references render the same triangles.
Usage: tools/make-env-scene.py [OUT_DIR]. Plain Python (tools/gltf_writer.py), CC0 1.0.
"""
import math
import os
import sys

from gltf_writer import Gltf, look_at_quaternion, quad

SEGMENTS, RINGS = 64, 32
EYE, TARGET, YFOV, ASPECT = (0.0, 1.2, 3.2), (0.0, 0.4, 0.0), 40.0, 4.0 / 3.0


def sphere(centre, radius, rings, segments):
    pos, nrm, idx = [], [], []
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


def box(centre, size):
    """An axis-aligned box standing on y = centre.y - size.y / 2, five faces (no bottom), outward flat normals."""
    (cx, cy, cz), (sx, sy, sz) = centre, size
    x0, x1, y0, y1, z0, z1 = cx - sx / 2, cx + sx / 2, cy - sy / 2, cy + sy / 2, cz - sz / 2, cz + sz / 2
    faces = [
        ([(x0, y1, z1), (x1, y1, z1), (x1, y1, z0), (x0, y1, z0)], (0, 1, 0)),
        ([(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)], (0, 0, 1)),
        ([(x1, y0, z0), (x0, y0, z0), (x0, y1, z0), (x1, y1, z0)], (0, 0, -1)),
        ([(x1, y0, z1), (x1, y0, z0), (x1, y1, z0), (x1, y1, z1)], (1, 0, 0)),
        ([(x0, y0, z0), (x0, y0, z1), (x0, y1, z1), (x0, y1, z0)], (-1, 0, 0)),
    ]
    pos, nrm, idx = [], [], []
    for corners, n in faces:
        p, i = quad(*corners)
        idx += [len(pos) + k for k in i]
        pos += p
        nrm += [n] * 4
    return pos, nrm, idx


def check_winding(pos, nrm, idx):
    """Every triangle counter-clockwise seen from the side its vertex normals point to."""
    for t in range(0, len(idx), 3):
        p0, p1, p2 = (pos[idx[t + k]] for k in range(3))
        u = [p1[k] - p0[k] for k in range(3)]
        v = [p2[k] - p0[k] for k in range(3)]
        c = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
        n = [sum(nrm[idx[t + k]][a] for k in range(3)) for a in range(3)]
        assert sum(a * b for a, b in zip(c, n)) > 0.0, "triangle wound against its normals"


def pbr(name, rgb, metallic, roughness):
    return {"name": name, "pbrMetallicRoughness": {"baseColorFactor": [*rgb, 1.0], "metallicFactor": metallic,
                                                   "roughnessFactor": roughness}}


def scene():
    g = Gltf("tools/make-env-scene.py")
    ground = g.material(pbr("ground", (0.5, 0.5, 0.5), 0.0, 1.0))
    white = g.material(pbr("diffuse sphere", (0.8, 0.8, 0.8), 0.0, 1.0))
    metal = g.material(pbr("metal sphere", (0.9, 0.9, 0.9), 1.0, 0.35))
    brown = g.material(pbr("box", (0.6, 0.3, 0.2), 0.0, 1.0))
    s = 2.0
    pos, idx = quad((-s, 0, s), (s, 0, s), (s, 0, -s), (-s, 0, -s))
    meshes = [("ground", (pos, [(0, 1, 0)] * 4, idx), ground),
              ("diffuse sphere", sphere((-0.7, 0.5, 0.0), 0.5, RINGS, SEGMENTS), white),
              ("metal sphere", sphere((0.7, 0.5, 0.0), 0.5, RINGS, SEGMENTS), metal),
              ("box", box((0.0, 0.3, -0.9), (0.4, 0.6, 0.4)), brown)]
    for name, (pos, nrm, idx), material in meshes:
        check_winding(pos, nrm, idx)
        g.mesh(name, pos, nrm, idx, material)
    g.doc["cameras"] = [{"name": "main", "type": "perspective",
                         "perspective": {"yfov": math.radians(YFOV), "aspectRatio": ASPECT, "znear": 0.05}}]
    g.node({"name": "camera", "camera": 0, "translation": list(EYE), "rotation": list(look_at_quaternion(EYE, TARGET))})
    return g


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "tests", "data",
                                                             "scenes", "EnvSpheres")
    os.makedirs(out, exist_ok=True)
    scene().write_with_bin(out, "EnvSpheres")


if __name__ == "__main__":
    main()
