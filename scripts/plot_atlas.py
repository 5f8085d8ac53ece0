#!/usr/bin/python3
"""Draws the UV layout of a result GLB (TEXCOORD_0 triangles, v down) to a PNG: plot_atlas.py IN.glb OUT.png"""
import json
import struct
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.collections import PolyCollection


def read_glb(path):
    data = open(path, "rb").read()
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    assert magic == b"glTF", "not a GLB"
    off = 12
    js, binary = None, None
    while off < length:
        clen, ctype = struct.unpack_from("<II", data, off)
        chunk = data[off + 8: off + 8 + clen]
        if ctype == 0x4E4F534A:
            js = json.loads(chunk)
        elif ctype == 0x004E4942:
            binary = chunk
        off += 8 + clen
    return js, binary


def accessor(js, binary, index):
    acc = js["accessors"][index]
    view = js["bufferViews"][acc["bufferView"]]
    ncomp = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[acc["type"]]
    fmt = {5126: "f", 5125: "I", 5123: "H", 5121: "B"}[acc["componentType"]]
    size = struct.calcsize(fmt)
    stride = view.get("byteStride", size * ncomp)
    base = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    out = []
    for i in range(acc["count"]):
        out.append(struct.unpack_from("<" + fmt * ncomp, binary, base + i * stride))
    return out


def main():
    js, binary = read_glb(sys.argv[1])
    tris = []
    for mesh in js["meshes"]:
        for prim in mesh["primitives"]:
            uv = accessor(js, binary, prim["attributes"]["TEXCOORD_0"])
            idx = [i[0] for i in accessor(js, binary, prim["indices"])]
            for t in range(0, len(idx), 3):
                tris.append([uv[idx[t]], uv[idx[t + 1]], uv[idx[t + 2]]])
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.add_collection(PolyCollection(tris, facecolors="#9ecae1", edgecolors="#08519c", linewidths=0.2))
    ax.set_xlim(0, 1)
    ax.set_ylim(1, 0)
    ax.set_aspect("equal")
    ax.set_title(sys.argv[1].split("/")[-2] if "/" in sys.argv[1] else sys.argv[1])
    fig.savefig(sys.argv[2], dpi=100, bbox_inches="tight")


if __name__ == "__main__":
    main()
