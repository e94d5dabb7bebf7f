#!/usr/bin/env python3
"""Writes tests/data/scenes/AlphaTest/ (AlphaTest.gltf + AlphaTest.bin, mask.png, blend.png): glTF alphaMode
MASK and BLEND on two quads in front of an opaque one, above a floor, lit by a sun. Metres, +Y up:

- floor: 4 x 4 m at y = 0 (x, z in [-2, 2]), normal +Y; base 0.8 grey, metallic 0, roughness 1; single-sided.
- "mask" quad: vertical at z = 0 facing +Z, x in [-1.2, -0.2], y in [0.2, 1.2]; baseColorTexture mask.png (8 x 8
  RGBA: RGB bytes (230, 128, 26), i.e. (0.9, 0.5, 0.1) sRGB-encoded; alpha a checkerboard of 255 and 0, 255 at
  the top-left texel), sampler NEAREST (mag and min), CLAMP_TO_EDGE; alphaMode MASK, alphaCutoff 0.5;
  doubleSided; metallic 0, roughness 1.
- "blend" quad: x in [0.2, 1.2], same y and z, facing +Z; baseColorFactor (0.2, 0.4, 0.9, 1.0) times
  blend.png (4 x 4 RGBA, RGB white, alpha by row from the top (v = 0): 64, 128, 191, 255), NEAREST, CLAMP_TO_EDGE;
  alphaMode BLEND; doubleSided; metallic 0, roughness 1.
- "back" quad: opaque, at z = -1 facing +Z, x in [-1.5, 1.5], y in [0, 1.5]; base 0.5 grey, metallic 0,
  roughness 1: what is seen through the holes is lit.
- "sun": a KHR_lights_punctual directional light, intensity 3 (lux, read as W/m2), white, travelling along
  SUN_DIRECTION (down, toward -Z and +X: from above the camera's left shoulder), so that the two quads' shadows
  fall behind them on the floor and on the back quad, where the camera sees them beside and through the quads.
- camera "main": at (0, 1.6, 3.2) looking at (0, 0.6, 0), up +Y, yfov 45 degrees, aspect ratio 1.

Both quads map uv (0, 0) to their top-left corner (u along +X, v down), as glTF lays images out. Flat normals.
Usage: tools/make-alpha-scene.py [OUT_DIR]. Plain Python (tools/gltf_writer.py), CC0 1.0.
"""
import math
import os
import sys

from gltf_writer import Gltf, quad, look_at_quaternion, png_rgba, NEAREST, CLAMP_TO_EDGE

EYE, TARGET, YFOV = (0.0, 1.6, 3.2), (0.0, 0.6, 0.0), 45.0
SUN_DIRECTION, SUN_INTENSITY = (0.5, -0.6, -1.0), 3.0
MASK_RGB = (230, 128, 26)  # round(255 x (0.9, 0.5, 0.1))
BLEND_ALPHA_ROWS = (64, 128, 191, 255)


def pbr(name, rgba, metallic=0.0, roughness=1.0):
    return {"name": name, "pbrMetallicRoughness": {"baseColorFactor": list(rgba), "metallicFactor": metallic,
                                                   "roughnessFactor": roughness}}


def vertical_quad(x0, x1, y0, y1, z):
    """A quad in the plane z facing +Z, with uv (0, 0) at its top-left corner (x0, y1), v down."""
    pos, idx = quad((x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z))
    uv = [(0.0, 1.0), (1.0, 1.0), (1.0, 0.0), (0.0, 0.0)]
    return pos, [(0.0, 0.0, 1.0)] * 4, uv, idx


def scene():
    g = Gltf("tools/make-alpha-scene.py")
    floor = g.material(pbr("floor", (0.8, 0.8, 0.8, 1.0)))
    mask_tex = g.texture("mask.png", NEAREST, NEAREST, CLAMP_TO_EDGE, CLAMP_TO_EDGE)
    m = {**pbr("mask", (1.0, 1.0, 1.0, 1.0)), "alphaMode": "MASK", "alphaCutoff": 0.5, "doubleSided": True}
    m["pbrMetallicRoughness"]["baseColorTexture"] = {"index": mask_tex}
    mask = g.material(m)
    blend_tex = g.texture("blend.png", NEAREST, NEAREST, CLAMP_TO_EDGE, CLAMP_TO_EDGE)
    m = {**pbr("blend", (0.2, 0.4, 0.9, 1.0)), "alphaMode": "BLEND", "doubleSided": True}
    m["pbrMetallicRoughness"]["baseColorTexture"] = {"index": blend_tex}
    blend = g.material(m)
    back = g.material(pbr("back", (0.5, 0.5, 0.5, 1.0)))

    pos, idx = quad((-2.0, 0.0, 2.0), (2.0, 0.0, 2.0), (2.0, 0.0, -2.0), (-2.0, 0.0, -2.0))
    g.mesh("floor", pos, [(0.0, 1.0, 0.0)] * 4, idx, floor)
    for name, (x0, x1, y0, y1, z), material in (("mask", (-1.2, -0.2, 0.2, 1.2, 0.0), mask),
                                                 ("blend", (0.2, 1.2, 0.2, 1.2, 0.0), blend)):
        pos, nrm, uv, idx = vertical_quad(x0, x1, y0, y1, z)
        g.mesh_uv(name, pos, nrm, uv, idx, material)
    pos, nrm, _, idx = vertical_quad(-1.5, 1.5, 0.0, 1.5, -1.0)
    g.mesh("back", pos, nrm, idx, back)

    g.light({"name": "sun", "type": "directional", "color": [1.0, 1.0, 1.0], "intensity": SUN_INTENSITY},
            {"name": "sun", "rotation": list(look_at_quaternion((0.0, 0.0, 0.0), SUN_DIRECTION))})
    g.doc["cameras"] = [{"name": "main", "type": "perspective",
                         "perspective": {"yfov": math.radians(YFOV), "aspectRatio": 1.0, "znear": 0.05}}]
    g.node({"name": "main", "camera": 0, "translation": list(EYE), "rotation": list(look_at_quaternion(EYE, TARGET))})
    return g


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "tests", "data",
                                                             "scenes", "AlphaTest")
    os.makedirs(out, exist_ok=True)
    checker = [[(*MASK_RGB, 255 if (i + j) % 2 == 0 else 0) for j in range(8)] for i in range(8)]
    with open(os.path.join(out, "mask.png"), "wb") as f:
        f.write(png_rgba(checker))
    rows = [[(255, 255, 255, a)] * 4 for a in BLEND_ALPHA_ROWS]
    with open(os.path.join(out, "blend.png"), "wb") as f:
        f.write(png_rgba(rows))
    scene().write_with_bin(out, "AlphaTest")


if __name__ == "__main__":
    main()
