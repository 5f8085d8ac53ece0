#!/usr/bin/env python3
"""Writes a glTF scene with a node hierarchy built from a one-primitive GLB (e.g. tests/data/mushroom-low.glb).

Usage: make-hierarchy-sample.py IN.glb OUT.glb

The geometry of IN (its mesh 0, primitive 0) is reused without copying: mesh "Halves" splits the
primitive's triangles into two primitives (two index accessors over the same buffer view), mesh
"Whole" is the primitive itself. Nodes: "Rig" (translation, rotation, non-uniform scale) with
children "Body" (a matrix, mesh "Halves") and "Arm" (rotation + translation, mesh "Whole"), and a
second root "Twin" (mirrored, mesh "Whole" again) with an empty child "Marker". scripts/validate-gltf.sh
bakes it to check that a result keeping a node hierarchy passes the Khronos validator.
"""
import json
import math
import struct
import sys

COMPONENT_SIZE = {5121: 1, 5123: 2, 5125: 4}


def read_glb(path):
    data = open(path, 'rb').read()
    magic, version, length = struct.unpack_from('<III', data, 0)
    if magic != 0x46546C67 or version != 2 or length != len(data):
        sys.exit(f'{path}: not a GLB 2.0 file')
    json_len, json_type = struct.unpack_from('<II', data, 12)
    doc = json.loads(data[20:20 + json_len])
    offset = 20 + json_len
    bin_len, bin_type = struct.unpack_from('<II', data, offset)
    return doc, data[offset + 8:offset + 8 + bin_len]


def write_glb(path, doc, binary):
    text = json.dumps(doc, separators=(',', ':')).encode()
    text += b' ' * (-len(text) % 4)
    binary += b'\0' * (-len(binary) % 4)
    total = 12 + 8 + len(text) + 8 + len(binary)
    with open(path, 'wb') as f:
        f.write(struct.pack('<III', 0x46546C67, 2, total))
        f.write(struct.pack('<II', len(text), 0x4E4F534A) + text)
        f.write(struct.pack('<II', len(binary), 0x004E4942) + binary)


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    doc, binary = read_glb(sys.argv[1])
    prim = doc['meshes'][0]['primitives'][0]
    indices = doc['accessors'][prim['indices']]
    size = COMPONENT_SIZE[indices['componentType']]
    first = indices['count'] // 6 * 3  # half of the triangles, whole triangles only
    halves = []
    for offset, count in ((0, first), (first, indices['count'] - first)):
        halves.append(dict(indices, byteOffset=indices.get('byteOffset', 0) + offset * size, count=count))
    doc['accessors'] += halves
    n = len(doc['accessors'])
    doc['meshes'] = [
        {'name': 'Halves', 'extras': {'split': 'by face order'},
         'primitives': [dict(prim, indices=n - 2), dict(prim, indices=n - 1)]},
        {'name': 'Whole', 'primitives': [prim]},
    ]
    s15, c15, h = math.sin(math.pi / 12), math.cos(math.pi / 12), math.sqrt(0.5)
    doc['nodes'] = [
        {'name': 'Rig', 'translation': [1, 2, 3], 'rotation': [0, 0, s15, c15], 'scale': [2, 0.5, 1.5],
         'children': [1, 2], 'extras': {'role': 'root'}},
        {'name': 'Body', 'matrix': [1.5, 0, 0, 0, 0, 0, 1.5, 0, 0, -1.5, 0, 0, 0, 1, 0, 1], 'mesh': 0},
        {'name': 'Arm', 'rotation': [0, h, 0, h], 'translation': [0, 0, 2], 'mesh': 1},
        {'name': 'Twin', 'translation': [-4, 0, 0], 'scale': [-1, 1, 1], 'mesh': 1, 'children': [4]},
        {'name': 'Marker', 'translation': [0, 1, 0]},
    ]
    doc['scenes'] = [{'name': 'Main', 'nodes': [0, 3]}]
    doc['scene'] = 0
    write_glb(sys.argv[2], doc, binary)


if __name__ == '__main__':
    main()
