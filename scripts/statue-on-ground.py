#!/usr/bin/env python3
"""Writes a statue-on-ground scene for profiling and peer comparisons: a scanned mesh (a glb such as
lucy_100k.glb, its nodes kept) standing on a 20 x 20 ground quad at y = 0, both Lambertian through
extras.phong (statue 0.8, ground 0.5), with a camera three metres away looking at it.

Usage: scripts/statue-on-ground.py IN.glb OUT.glb"""
import json, struct, sys, math

if len(sys.argv) != 3:
    sys.exit(__doc__)
src, out = sys.argv[1], sys.argv[2]
data = open(src, 'rb').read()
jl = struct.unpack('<I', data[12:16])[0]
js = json.loads(data[20:20 + jl])
off = 20 + jl
bl = struct.unpack('<I', data[off:off + 4])[0]
binary = bytearray(data[off + 8:off + 8 + bl])
while len(binary) % 4:
    binary.append(0)
h = 10.0
pos = [-h, 0, -h, h, 0, -h, h, 0, h, -h, 0, h]
nrm = [0, 1, 0] * 4
idx = [0, 2, 1, 0, 3, 2]
views = js['bufferViews']; accs = js['accessors']
def add(raw, target):
    views.append({"buffer": 0, "byteOffset": len(binary), "byteLength": len(raw), "target": target})
    binary.extend(raw)
    while len(binary) % 4:
        binary.append(0)
    return len(views) - 1
p = add(struct.pack('<12f', *pos), 34962)
n = add(struct.pack('<12f', *nrm), 34962)
i = add(struct.pack('<6I', *idx), 34963)
accs += [{"bufferView": p, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-h, 0, -h], "max": [h, 0, h]},
         {"bufferView": n, "componentType": 5126, "count": 4, "type": "VEC3"},
         {"bufferView": i, "componentType": 5125, "count": 6, "type": "SCALAR"}]
a = len(accs)
mats = js.setdefault('materials', [])
for m in mats:
    m['extras'] = {"phong": {"diffuse": [0.8] * 3, "specular": [0, 0, 0], "exponent": 1}}
mats.append({"name": "ground", "extras": {"phong": {"diffuse": [0.5] * 3, "specular": [0, 0, 0], "exponent": 1}}})
js['meshes'].append({"name": "ground", "primitives": [{"attributes": {"POSITION": a - 3, "NORMAL": a - 2}, "indices": a - 1, "material": len(mats) - 1}]})
js['nodes'].append({"name": "ground", "mesh": len(js['meshes']) - 1})
# Camera at (2.2, 1.4, 3.2) looking at (0, 0.8, 0).
eye, tgt = [2.2, 1.4, 3.2], [0, 0.8, 0]
f = [t - e for t, e in zip(tgt, eye)]; l = math.sqrt(sum(x * x for x in f)); f = [x / l for x in f]
z = [-x for x in f]; up = [0, 1, 0]
xax = [up[1] * z[2] - up[2] * z[1], up[2] * z[0] - up[0] * z[2], up[0] * z[1] - up[1] * z[0]]
l = math.sqrt(sum(x * x for x in xax)); xax = [x / l for x in xax]
yax = [z[1] * xax[2] - z[2] * xax[1], z[2] * xax[0] - z[0] * xax[2], z[0] * xax[1] - z[1] * xax[0]]
js['cameras'] = [{"type": "perspective", "perspective": {"yfov": math.radians(40), "znear": 0.01, "aspectRatio": 1.0}}]
js['nodes'].append({"name": "camera", "camera": 0, "matrix": xax + [0] + yax + [0] + z + [0] + eye + [1]})
js['scenes'][js.get('scene', 0)]['nodes'] += [len(js['nodes']) - 2, len(js['nodes']) - 1]
js['buffers'] = [{"byteLength": len(binary)}]
j = json.dumps(js).encode()
while len(j) % 4:
    j += b' '
glb = struct.pack('<III', 0x46546C67, 2, 12 + 8 + len(j) + 8 + len(binary)) + struct.pack('<II', len(j), 0x4E4F534A) + j + struct.pack('<II', len(binary), 0x004E4942) + bytes(binary)
open(out, 'wb').write(glb)
