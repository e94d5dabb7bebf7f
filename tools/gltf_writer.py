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
