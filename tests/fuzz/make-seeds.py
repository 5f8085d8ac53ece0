#!/usr/bin/env python3
"""Writes the seeds of the decoder fuzz targets into tests/fuzz/seeds/ from the glTF assets that
tests/assets/make-assets.sh makes (ASSETS_DIR; the CTest fixture puts them in build/gltf-assets):

  draco-<mesh>.bin       fuzz_draco's input: a selector byte (0: every attribute as float), then the
                         Draco bitstream of that mesh of scene-draco.glb
  meshopt-<view>.bin     fuzz_meshopt's input: mode, filter, stride, count (2 bytes LE), then the
                         encoded bytes of that compressed buffer view of scene-meshopt-cc.glb
  scene-*.glb            the compressed GLBs themselves, seeds of fuzz_gltf

  image-*.png, image-*.jpg  fuzz_image's input (with --images, no assets needed): an 8×6
                         gradient as an 8-bit and a 16-bit PNG and a JPEG (Pillow)

The seeds are committed (fuzz.sh runs without the test build); rerun this after changing the assets.
Usage: tests/fuzz/make-seeds.py ASSETS_DIR | --images
"""
import json
import os
import shutil
import struct
import sys

MODES = {"ATTRIBUTES": 0, "TRIANGLES": 1, "INDICES": 2}
FILTERS = {"NONE": 0, "OCTAHEDRAL": 1, "QUATERNION": 2, "EXPONENTIAL": 3}


def split_glb(path):
    data = open(path, "rb").read()
    json_length = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + json_length])
    bin_length = struct.unpack_from("<I", data, 20 + json_length)[0]
    return doc, data[28 + json_length:28 + json_length + bin_length]


def images(out):
    from PIL import Image  # Debian python3-pil (matplotlib's dependency)
    rgb = Image.new("RGB", (8, 6))
    rgb.putdata([(x * 32, y * 40, 255 - x * 20) for y in range(6) for x in range(8)])
    rgb.save(os.path.join(out, "image-rgb8.png"))
    rgb.save(os.path.join(out, "image-rgb.jpg"), quality=90)
    gray16 = Image.new("I;16", (8, 6))
    gray16.putdata([x * 8000 + y * 1000 for y in range(6) for x in range(8)])
    gray16.save(os.path.join(out, "image-gray16.png"))


def main():
    if len(sys.argv) == 2 and sys.argv[1] == "--images":
        out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "seeds")
        os.makedirs(out, exist_ok=True)
        images(out)
        return
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    assets = sys.argv[1]
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "seeds")
    os.makedirs(out, exist_ok=True)
    doc, binary = split_glb(os.path.join(assets, "scene-draco.glb"))
    for m, mesh in enumerate(doc["meshes"]):
        view = doc["bufferViews"][mesh["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["bufferView"]]
        start = view.get("byteOffset", 0)
        with open(os.path.join(out, f"draco-{m}.bin"), "wb") as f:
            f.write(b"\0" + binary[start:start + view["byteLength"]])
    doc, binary = split_glb(os.path.join(assets, "scene-meshopt-cc.glb"))
    for v, view in enumerate(doc["bufferViews"]):
        ext = view.get("extensions", {}).get("EXT_meshopt_compression")
        if not ext:
            continue
        start = ext.get("byteOffset", 0)
        header = bytes([MODES[ext["mode"]], FILTERS[ext.get("filter", "NONE")], ext["byteStride"]])
        with open(os.path.join(out, f"meshopt-{v}.bin"), "wb") as f:
            f.write(header + struct.pack("<H", ext["count"]) + binary[start:start + ext["byteLength"]])
    for name in ("scene-draco.glb", "scene-meshopt-cc.glb", "scene-quantized.glb"):
        shutil.copyfile(os.path.join(assets, name), os.path.join(out, name))


if __name__ == "__main__":
    main()
