#!/usr/bin/env python3
"""Writes a small glb lit by a map and a point light, for scripts/peers/equal_error.py: a unit sphere
(icosphere of 5,120 triangles with vertex normals, Lambertian 0.8) on a 20 x 20 ground quad at y = -1
(Lambertian 0.5), a KHR_lights_punctual point light of color (1, 0.9, 0.8) and intensity 30 (W/sr)
at (1.5, 3, 1.5), and a camera at (0, 1, 6) looking at (0, -0.4, 0) with a 40 degree vertical field of
view. Under the courtyard map (ground irradiance about 2) the light adds about as much again below it.

Usage: scripts/peers/point-light-scene.py OUT.glb"""
import json
import math
import struct
import sys

import numpy as np


def icosphere(level):
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t),
         (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9),
         (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    v = [np.array(p, float) / np.linalg.norm(p) for p in v]
    for _ in range(level):
        mids, f2 = {}, []

        def mid(a, b):
            k = (min(a, b), max(a, b))
            if k not in mids:
                m = v[a] + v[b]
                v.append(m / np.linalg.norm(m))
                mids[k] = len(v) - 1
            return mids[k]
        for a, b, c in f:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            f2 += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = f2
    v, f = np.array(v), np.array(f, dtype=np.uint32)
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    flip = (n * v[f].mean(1)).sum(1) < 0  # counter-clockwise seen from outside: glTF front faces
    f[flip] = f[flip][:, ::-1]
    return v.astype(np.float32), f


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    sv, sf = icosphere(4)
    h = 10.0
    gv = np.array([[-h, -1, -h], [-h, -1, h], [h, -1, h], [h, -1, -h]], np.float32)
    gn = np.tile(np.array([[0, 1, 0]], np.float32), (4, 1))
    gf = np.array([[0, 1, 2], [0, 2, 3]], np.uint32)
    binary, views, accs = bytearray(), [], []

    def add(arr, target, kind, minmax=False):
        views.append({'buffer': 0, 'byteOffset': len(binary), 'byteLength': arr.nbytes,
                      'target': target})
        binary.extend(arr.tobytes())
        a = {'bufferView': len(views) - 1, 'componentType': 5126 if arr.dtype == np.float32 else 5125,
             'count': arr.size // (3 if kind == 'VEC3' else 1), 'type': kind}
        if minmax:
            a['min'], a['max'] = arr.min(0).tolist(), arr.max(0).tolist()
        accs.append(a)
        return len(accs) - 1

    meshes = []
    for name, v, n, f, mat in (('sphere', sv, sv, sf, 0), ('ground', gv, gn, gf, 1)):
        p = add(v, 34962, 'VEC3', True)
        q = add(n, 34962, 'VEC3')
        i = add(f.reshape(-1), 34963, 'SCALAR')
        meshes.append({'name': name, 'primitives': [
            {'attributes': {'POSITION': p, 'NORMAL': q}, 'indices': i, 'material': mat}]})
    mats = [{'name': name, 'pbrMetallicRoughness': {'baseColorFactor': [a, a, a, 1.0],
                                                    'metallicFactor': 0.0, 'roughnessFactor': 1.0},
             'extras': {'phong': {'diffuse': [a] * 3, 'specular': [0, 0, 0], 'exponent': 1}}}
            for name, a in (('sphere', 0.8), ('ground', 0.5))]
    eye, tgt = np.array([0.0, 1.0, 6.0]), np.array([0.0, -0.4, 0.0])
    z = (eye - tgt) / np.linalg.norm(eye - tgt)  # the camera looks down its local -Z
    x = np.cross([0, 1, 0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    cam = np.eye(4)
    cam[:3, 0], cam[:3, 1], cam[:3, 2], cam[:3, 3] = x, y, z, eye
    js = {'asset': {'version': '2.0', 'generator': 'scripts/peers/point-light-scene.py'},
          'extensionsUsed': ['KHR_lights_punctual'],
          'extensions': {'KHR_lights_punctual': {'lights': [
              {'name': 'point', 'type': 'point', 'color': [1.0, 0.9, 0.8], 'intensity': 30.0}]}},
          'scene': 0, 'scenes': [{'nodes': [0, 1, 2, 3]}],
          'nodes': [{'name': 'sphere', 'mesh': 0}, {'name': 'ground', 'mesh': 1},
                    {'name': 'point', 'translation': [1.5, 3.0, 1.5],
                     'extensions': {'KHR_lights_punctual': {'light': 0}}},
                    {'name': 'camera', 'camera': 0, 'matrix': cam.T.reshape(-1).tolist()}],
          'cameras': [{'type': 'perspective', 'perspective': {
              'yfov': math.radians(40.0), 'aspectRatio': 1.0, 'znear': 0.01}}],
          'meshes': meshes, 'materials': mats, 'accessors': accs, 'bufferViews': views,
          'buffers': [{'byteLength': len(binary)}]}
    j = json.dumps(js).encode()
    j += b' ' * (-len(j) % 4)
    binary.extend(b'\0' * (-len(binary) % 4))
    glb = struct.pack('<III', 0x46546C67, 2, 12 + 8 + len(j) + 8 + len(binary))
    glb += struct.pack('<II', len(j), 0x4E4F534A) + j
    glb += struct.pack('<II', len(binary), 0x004E4942) + bytes(binary)
    open(sys.argv[1], 'wb').write(glb)


if __name__ == '__main__':
    main()
