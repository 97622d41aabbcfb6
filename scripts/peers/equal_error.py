#!/usr/bin/env python3
"""Equal-error time of embrace against Mitsuba 3 (llvm_ad_rgb) on one glTF binary scene.

Usage (in the Mitsuba 3 peer harness's venv, which has mitsuba and numpy):
    python scripts/peers/equal_error.py BIN SCENE.glb [--env MAP.exr] [--env-scale S]
        [--res 160] [--spp 16,64,256] [--ref-spp 4096] [--embrace-args "..."]
        [--eye X,Y,Z --target X,Y,Z [--fov DEG]]

The scene is read by a small glb reader of its own (node transforms, indexed triangles, POSITION and
NORMAL) and written twice, with the same content: as a Mitsuba scene dict (meshes as PLY files,
Lambertian `diffuse` reflectance from extras.phong.diffuse or baseColorFactor, two-sided as embrace's
surfaces are; emissive materials as one-sided `area` emitters of radiance emissiveFactor x
KHR_materials_emissive_strength; KHR_lights_punctual point lights as `point` emitters of radiant
intensity color x intensity in W/sr; the map as `envmap` with the same lat-long convention, or a black
environment without --env) and as a copy of the glb for embrace whose materials carry the same
Lambertian reflectance as extras.phong (so neither renderer sees a specular lobe).

The reference is Mitsuba's (multijitter, --ref-spp samples), cached in
$HOME/.cache/embrace-peers/refs. Both renderers are timed on the render alone (Mitsuba: mi.render after
a warm-up render; embrace: the --stats key seconds_render), best of 2 runs with different seeds,
embrace and Mitsuba interleaved. Error: relative RMSE of the luminance over the foreground (pixels whose
centre's camera ray hits the scene). Per renderer err = c t^(-1/2) is fitted over the budgets; the time
embrace needs for Mitsuba's error is (c_embrace / c_mitsuba)^2 of Mitsuba's: below 1, embrace is faster.
"""
import argparse
import hashlib
import json
import math
import os
import shlex
import struct
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

LUM = np.array([0.2126, 0.7152, 0.0722])
CACHE_TAG = 'equal_error-v2'


# ------------------------------------------------------------------------------------ glb reading
def read_glb(path):
    """The JSON chunk (a dict) and the BIN chunk (bytes) of a glTF binary file."""
    data = open(path, 'rb').read()
    magic, version, _ = struct.unpack('<III', data[:12])
    if magic != 0x46546C67 or version != 2:
        sys.exit(f'{path}: not a glTF 2.0 binary file')
    js, binary, off = None, b'', 12
    while off + 8 <= len(data):
        length, kind = struct.unpack('<II', data[off:off + 8])
        chunk = data[off + 8:off + 8 + length]
        if kind == 0x4E4F534A:
            js = json.loads(chunk)
        elif kind == 0x004E4942:
            binary = chunk
        off += 8 + length
    if js is None:
        sys.exit(f'{path}: no JSON chunk')
    return js, binary


def write_glb(path, js, binary):
    j = json.dumps(js).encode()
    j += b' ' * (-len(j) % 4)
    b = bytes(binary) + b'\0' * (-len(binary) % 4)
    out = struct.pack('<III', 0x46546C67, 2, 12 + 8 + len(j) + (8 + len(b) if b else 0))
    out += struct.pack('<II', len(j), 0x4E4F534A) + j
    if b:
        out += struct.pack('<II', len(b), 0x004E4942) + b
    open(path, 'wb').write(out)


COMPONENT = {5120: 'i1', 5121: 'u1', 5122: '<i2', 5123: '<u2', 5125: '<u4', 5126: '<f4'}
WIDTH = {'SCALAR': 1, 'VEC2': 2, 'VEC3': 3, 'VEC4': 4}


def accessor(js, binary, i):
    """Accessor i as an (count, width) float64 or int64 array (byteStride honoured)."""
    a = js['accessors'][i]
    dt = np.dtype(COMPONENT[a['componentType']])
    w = WIDTH[a['type']]
    if 'bufferView' not in a:
        return np.zeros((a['count'], w))
    bv = js['bufferViews'][a['bufferView']]
    if bv.get('buffer', 0) != 0:
        sys.exit('only the glb\'s own BIN buffer is supported')
    start = bv.get('byteOffset', 0) + a.get('byteOffset', 0)
    stride = bv.get('byteStride', dt.itemsize * w)
    raw = np.frombuffer(binary, np.uint8, stride * (a['count'] - 1) + dt.itemsize * w, start)
    rows = np.lib.stride_tricks.as_strided(raw, (a['count'], dt.itemsize * w), (stride, 1))
    arr = np.ascontiguousarray(rows).view(dt).reshape(a['count'], w)
    if a.get('sparse'):
        sys.exit('sparse accessors are not supported')
    return arr.astype(np.int64 if dt.kind in 'iu' else np.float64)


def local_matrix(node):
    """A node's local transform (4x4, column vectors): its matrix, or T R S."""
    if 'matrix' in node:
        return np.array(node['matrix'], dtype=np.float64).reshape(4, 4).T
    t = node.get('translation', [0, 0, 0])
    x, y, z, w = node.get('rotation', [0, 0, 0, 1])
    s = node.get('scale', [1, 1, 1])
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m = np.eye(4)
    m[:3, :3] = r * np.array(s)[None, :]
    m[:3, 3] = t
    return m


def world_nodes(js):
    """(node index, world matrix) for every node of the default scene, parents first."""
    scene = js['scenes'][js.get('scene', 0)]
    out, stack = [], [(n, np.eye(4)) for n in reversed(scene['nodes'])]
    while stack:
        n, parent = stack.pop()
        m = parent @ local_matrix(js['nodes'][n])
        out.append((n, m))
        stack += [(c, m) for c in reversed(js['nodes'][n].get('children', []))]
    return out


def material_of(js, index):
    """(Lambertian reflectance RGB, emitted radiance RGB or None) of a material index."""
    if index is None:
        return [1.0, 1.0, 1.0], None
    m = js['materials'][index]
    name = m.get('name', f'material {index}')
    phong = m.get('extras', {}).get('phong')
    if phong is not None:
        if any(float(x) != 0 for x in phong.get('specular', [0, 0, 0])):
            sys.exit(f'{name}: extras.phong has a specular lobe; only Lambertian materials are compared')
        rho = [float(x) for x in phong['diffuse']]
    else:
        pbr = m.get('pbrMetallicRoughness', {})
        if 'baseColorTexture' in pbr:
            sys.exit(f'{name}: baseColorTexture is not supported here')
        rho = [float(x) for x in pbr.get('baseColorFactor', [1, 1, 1, 1])[:3]]
    e = [float(x) for x in m.get('emissiveFactor', [0, 0, 0])]
    e = [x * float(m.get('extensions', {}).get('KHR_materials_emissive_strength', {})
                   .get('emissiveStrength', 1.0)) for x in e]
    return rho, (e if any(x > 0 for x in e) else None)


def read_scene(path):
    """Triangles (world space) grouped by material, punctual lights and the first camera."""
    js, binary = read_glb(path)
    groups, lights, camera = {}, [], None
    for n, m in world_nodes(js):
        node = js['nodes'][n]
        if 'mesh' in node:
            nm = np.linalg.inv(m[:3, :3]).T
            for p in js['meshes'][node['mesh']]['primitives']:
                if p.get('mode', 4) != 4:
                    sys.exit(f'{path}: only triangle lists are supported')
                v = accessor(js, binary, p['attributes']['POSITION'])
                f = (accessor(js, binary, p['indices']).reshape(-1, 3) if 'indices' in p
                     else np.arange(len(v)).reshape(-1, 3))
                v = v @ m[:3, :3].T + m[:3, 3]
                nrm = None
                if 'NORMAL' in p['attributes']:
                    nrm = accessor(js, binary, p['attributes']['NORMAL']) @ nm.T
                    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-30)
                if np.linalg.det(m[:3, :3]) < 0:  # a mirroring transform turns the winding over
                    f = f[:, ::-1]
                groups.setdefault(p.get('material'), []).append((v, nrm, f))
        ext = node.get('extensions', {}).get('KHR_lights_punctual')
        if ext is not None:
            light = js['extensions']['KHR_lights_punctual']['lights'][ext['light']]
            if light['type'] != 'point':
                sys.exit(f'{path}: light {ext["light"]} is a {light["type"]} light; only point lights')
            c = [float(x) * float(light.get('intensity', 1.0)) for x in light.get('color', [1, 1, 1])]
            lights.append({'position': m[:3, 3].tolist(), 'intensity': c})
        if 'camera' in node and camera is None:
            cam = js['cameras'][node['camera']]
            if cam['type'] != 'perspective':
                sys.exit(f'{path}: only perspective cameras')
            camera = {'origin': m[:3, 3], 'forward': -m[:3, 2] / np.linalg.norm(m[:3, 2]),
                      'up': m[:3, 1] / np.linalg.norm(m[:3, 1]),
                      'fov': math.degrees(cam['perspective']['yfov'])}
    return js, binary, groups, lights, camera


def lambertian_copy(js, binary, dst):
    """The glb for embrace: every material's reflectance as extras.phong (no specular lobe), so that
    embrace shades exactly the Lambertian BRDF Mitsuba's `diffuse` is."""
    js = json.loads(json.dumps(js))
    for i, m in enumerate(js.get('materials', [])):
        rho, _ = material_of(js, i)
        m['extras'] = dict(m.get('extras', {}), phong={'diffuse': rho, 'specular': [0, 0, 0],
                                                       'exponent': 1})
    write_glb(dst, js, binary)


def write_ply(path, v, nrm, f):
    props = ['x', 'y', 'z'] + (['nx', 'ny', 'nz'] if nrm is not None else [])
    header = ('ply\nformat binary_little_endian 1.0\n' f'element vertex {len(v)}\n'
              + ''.join(f'property float {p}\n' for p in props)
              + f'element face {len(f)}\nproperty list uchar uint vertex_indices\nend_header\n')
    vert = (np.concatenate([v, nrm], 1) if nrm is not None else v).astype('<f4')
    face = np.zeros(len(f), dtype=[('n', 'u1'), ('i', '<u4', 3)])
    face['n'] = 3
    face['i'] = f
    with open(path, 'wb') as out:
        out.write(header.encode('ascii'))
        out.write(vert.tobytes())
        out.write(face.tobytes())


# ------------------------------------------------------------------------------ the Mitsuba side
def camera_of(args, camera):
    if args.eye:
        eye = np.array([float(x) for x in args.eye.split(',')])
        tgt = np.array([float(x) for x in args.target.split(',')])
        fwd = (tgt - eye) / np.linalg.norm(tgt - eye)
        return {'origin': eye, 'forward': fwd, 'up': np.array([0.0, 1.0, 0.0]), 'fov': args.fov}
    if camera is None:
        sys.exit('the scene has no camera: give --eye and --target')
    if args.fov:
        camera = dict(camera, fov=args.fov)
    return camera


def mitsuba_dict(mi, groups, js, lights, cam, args, plydir, res, sampler):
    d = {'type': 'scene', 'integrator': {'type': 'path', 'max_depth': -1}}
    d['sensor'] = {
        'type': 'perspective', 'fov': cam['fov'], 'fov_axis': 'y', 'near_clip': 0.001,
        'far_clip': 1e5,
        'to_world': mi.ScalarTransform4f().look_at(origin=cam['origin'].tolist(),
                                                   target=(cam['origin'] + cam['forward']).tolist(),
                                                   up=cam['up'].tolist()),
        'sampler': {'type': sampler, 'sample_count': 16},
        'film': {'type': 'hdrfilm', 'width': res, 'height': res, 'pixel_format': 'rgb',
                 'component_format': 'float32', 'rfilter': {'type': 'box'}}}
    for k, (mat, parts) in enumerate(sorted(groups.items(), key=lambda g: (g[0] is None, g[0] or 0))):
        rho, emit = material_of(js, mat)
        for j, (v, nrm, f) in enumerate(parts):
            ply = os.path.join(plydir, f'm{k}_{j}.ply')
            write_ply(ply, v, nrm, f)
            shape = {'type': 'ply', 'filename': ply, 'face_normals': nrm is None,
                     'bsdf': {'type': 'twosided', 'bsdf': {
                         'type': 'diffuse', 'reflectance': {'type': 'rgb', 'value': rho}}}}
            if emit is not None:
                shape['emitter'] = {'type': 'area', 'radiance': {'type': 'rgb', 'value': emit}}
            d[f'shape_{k}_{j}'] = shape
    for i, light in enumerate(lights):
        d[f'light_{i}'] = {'type': 'point', 'position': light['position'],
                           'intensity': {'type': 'rgb', 'value': light['intensity']}}
    if args.env:
        d['env'] = {'type': 'envmap', 'filename': args.mitsuba_env, 'scale': args.env_scale}
    return d


def spec_copy(img):
    """A lat-long image (H x W) as (2H+1) x W rows whose Mitsuba look-up is SPEC's bilinear look-up
    of the original. Mitsuba puts row k at v = k/(rows - 1), SPEC puts row j at (j + 0.5)/H; SPEC's
    field is linear in v between its row centres and constant over the polar caps, and every kink
    lies on one of the new rows k/(2H): r0, r0, (r0+r1)/2, r1, ..., r_{H-1}, r_{H-1}."""
    out = np.empty((2 * img.shape[0] + 1,) + img.shape[1:], dtype=np.float32)
    out[1::2] = img
    out[0], out[-1] = img[0], img[-1]
    out[2:-1:2] = 0.5 * (img[:-1] + img[1:])
    return out


def camera_rays(cam, res):
    """Directions through the pixel centres (x right, y down), the pinhole model both renderers use."""
    fwd = cam['forward'] / np.linalg.norm(cam['forward'])
    right = np.cross(fwd, cam['up'])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    t = math.tan(math.radians(cam['fov']) / 2)
    ys, xs = np.mgrid[0:res, 0:res] + 0.5
    sx = (2 * xs / res - 1) * t
    sy = (1 - 2 * ys / res) * t
    d = sx[..., None] * right + sy[..., None] * up + fwd
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def foreground(mi, scene, cam, res):
    d = camera_rays(cam, res).reshape(-1, 3)
    o = np.tile(cam['origin'], (len(d), 1))
    ray = mi.Ray3f(mi.Point3f(*[mi.Float(o[:, i].astype(np.float32)) for i in range(3)]),
                   mi.Vector3f(*[mi.Float(d[:, i].astype(np.float32)) for i in range(3)]))
    return np.array(scene.ray_test(ray), dtype=bool).reshape(res, res)


# ----------------------------------------------------------------------------------------- main
def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('embrace', help='the embrace binary')
    ap.add_argument('scene', help='a .glb scene')
    ap.add_argument('--env', help='lat-long map (.exr or .hdr) for both renderers; none: black')
    ap.add_argument('--env-scale', type=float, default=1.0)
    ap.add_argument('--res', type=int, default=160, help='square image side in pixels')
    ap.add_argument('--spp', default='16,64,256', help='budgets timed per renderer')
    ap.add_argument('--ref-spp', type=int, default=4096, help="samples of Mitsuba's reference")
    ap.add_argument('--reps', type=int, default=2, help='runs per budget (the fastest counts)')
    ap.add_argument('--threads', type=int, default=2)
    ap.add_argument('--embrace-args', default='', help='more arguments for embrace render')
    ap.add_argument('--eye', help='X,Y,Z: replaces the file\'s camera in both renderers')
    ap.add_argument('--target', help='X,Y,Z, with --eye')
    ap.add_argument('--fov', type=float, default=None, help='vertical field of view, degrees')
    ap.add_argument('--independent', action='store_true',
                    help="also time Mitsuba's independent sampler")
    ap.add_argument('--raw-map', action='store_true',
                    help='give Mitsuba the map file as it is (its rows sit at j/(H-1), not SPEC\'s '
                         '(j+0.5)/H) instead of the SPEC copy')
    ap.add_argument('--reference-only', action='store_true',
                    help='render and cache the reference, time nothing')
    ap.add_argument('--keep', help='folder to keep the last embrace and Mitsuba images in')
    args = ap.parse_args()
    if bool(args.eye) != bool(args.target):
        sys.exit('--eye and --target go together')
    if args.eye and args.fov is None:
        args.fov = 40.0

    import mitsuba as mi
    import drjit as dr
    mi.set_variant('llvm_ad_rgb')
    dr.set_thread_count(args.threads)

    js, binary, groups, lights, camera = read_scene(args.scene)
    cam = camera_of(args, camera)
    tmp = tempfile.mkdtemp(prefix='embrace-equal-error-')
    if args.env:
        args.mitsuba_env = os.path.abspath(args.env)
        if not args.raw_map:
            img = np.array(mi.Bitmap(args.env), dtype=np.float32)[..., :3]
            args.mitsuba_env = os.path.join(tmp, 'map-spec-copy.exr')
            mi.Bitmap(spec_copy(img)).write(args.mitsuba_env)
    glb = os.path.join(tmp, 'scene.glb')
    lambertian_copy(js, binary, glb)
    res, spps = args.res, [int(s) for s in args.spp.split(',')]

    def load(sampler):
        return mi.load_dict(mitsuba_dict(mi, groups, js, lights, cam, args, tmp, res, sampler))

    jsc = load('multijitter')
    fg = foreground(mi, jsc, cam, res)

    key = hashlib.sha256()
    key.update(open(args.scene, 'rb').read())
    if args.env:
        key.update(open(args.env, 'rb').read())
    key.update(repr((CACHE_TAG, args.raw_map, args.env_scale, res, args.ref_spp, cam['origin'].tolist(),
                     cam['forward'].tolist(), cam['up'].tolist(), cam['fov'])).encode())
    cache = os.path.join(os.environ.get('HOME', '.'), '.cache', 'embrace-peers', 'refs')
    os.makedirs(cache, exist_ok=True)
    reff = os.path.join(cache, f'{os.path.basename(args.scene)}-{key.hexdigest()[:16]}.npy')
    if not os.path.exists(reff):
        print(f'rendering the reference with Mitsuba multijitter ({args.ref_spp} spp, once)...',
              flush=True)
        t0, acc, done = time.perf_counter(), 0.0, 0
        while done < args.ref_spp:
            n = min(256, args.ref_spp - done)
            acc = acc + np.array(mi.render(jsc, spp=n, seed=1000 + done), np.float64)[..., :3] * n
            done += n
        np.save(reff, (acc / done).astype(np.float32))
        print(f'  {time.perf_counter() - t0:.0f} s', flush=True)
    ref = np.load(reff).astype(np.float64)
    rl = ref[fg] @ LUM
    print(f'scene {os.path.basename(args.scene)}: {res}x{res}, foreground {fg.sum()} px, '
          f'reference {args.ref_spp} spp, foreground mean luminance {rl.mean():.6g}', flush=True)
    if args.reference_only:
        shutil.rmtree(tmp)
        return

    def err(img):
        x = img[fg] @ LUM
        return float(np.sqrt(np.mean((x - rl) ** 2)) / rl.mean()), float(x.mean())

    if args.env:
        envargs = ['--env', os.path.abspath(args.env), '--env-mapping', 'latlong',
                   '--env-scale', repr(args.env_scale)]
    else:
        # An explicit all-black map: a binary that lights a scene without a map by a default sky
        # would otherwise add light Mitsuba's scene does not have.
        black = os.path.join(tmp, 'black.exr')
        mi.Bitmap(np.zeros((4, 8, 3), np.float32)).write(black)
        envargs = ['--env', black, '--env-mapping', 'latlong']
    camargs = []
    if args.eye:
        camargs = ['--eye', args.eye, '--target', args.target, '--fov', repr(args.fov)]
    elif args.fov:
        camargs = ['--fov', repr(args.fov)]
    out, st = os.path.join(tmp, 'e.exr'), os.path.join(tmp, 'e.json')
    last_cmd = None

    def embrace(spp, seed):
        nonlocal last_cmd
        cmd = [args.embrace, 'render', glb, '-o', out, '--stats', st, '--width', str(res),
               '--height', str(res), '--spp', str(spp), '--seed', str(seed), '--max-depth', '64',
               '--threads', str(args.threads), '--quiet'] + envargs + camargs \
            + shlex.split(args.embrace_args)
        last_cmd = cmd
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f'embrace failed ({r.returncode}): {" ".join(cmd)}\n{r.stderr}')
        img = np.array(mi.Bitmap(out), dtype=np.float64)[..., :3]
        return json.load(open(st))['seconds_render'], img

    renderers = {'mitsuba-multijitter': jsc}
    if args.independent:
        renderers['mitsuba-independent'] = load('independent')
    for s in renderers.values():  # compiles the kernels outside the timings
        for spp in spps:
            mi.render(s, spp=spp, seed=99999)

    rows, means = [], {}
    for spp in spps:
        best = {}
        for rep in range(args.reps):
            t, img = embrace(spp, rep + 1)
            e, m = err(img)
            means.setdefault('embrace', []).append((spp, m, e))
            best['embrace'] = min(best.get('embrace', (1e30, 0)), (t, e))
            for tag, s in renderers.items():
                t0 = time.perf_counter()
                img = np.array(mi.render(s, spp=spp, seed=rep + 1), np.float64)[..., :3]
                t = time.perf_counter() - t0
                e, m = err(img)
                means.setdefault(tag, []).append((spp, m, e))
                best[tag] = min(best.get(tag, (1e30, 0)), (t, e))
        for tag, (t, e) in best.items():
            rows.append((tag, spp, t, e))
            print(f'{tag:20s} {spp:5d} spp  {t:8.3f} s  {t / spp * 1e3:8.3f} ms/spp  '
                  f'rel. RMSE {e * 100:7.3f} %', flush=True)
    if args.keep:
        os.makedirs(args.keep, exist_ok=True)
        np.save(os.path.join(args.keep, 'reference.npy'), ref)
        np.save(os.path.join(args.keep, 'embrace.npy'), np.array(mi.Bitmap(out))[..., :3])

    def c_of(tag):
        rr = [r for r in rows if r[0] == tag]
        return float(np.exp(np.mean([math.log(r[3]) + 0.5 * math.log(r[2]) for r in rr])))

    shutil.rmtree(tmp)
    ce = c_of('embrace')
    print(f'\nembrace command (last budget): {" ".join(shlex.quote(c) for c in last_cmd)}')
    print('| renderer | c = err * sqrt(t) | equal-error time, embrace / it | s per spp at '
          f'{spps[-1]} spp | foreground mean vs reference |')
    print('|---|---|---|---|---|')
    nfg = int(fg.sum())
    for tag in ['embrace'] + list(renderers):
        # pooled mean over all runs, each weighted by its inverse variance (rel. RMSE^2 / N)
        ms = means[tag]
        w = np.array([1 / (e * e / nfg) for _, _, e in ms])
        mean = float(np.sum(w * np.array([m for _, m, _ in ms])) / w.sum())
        se = float(math.sqrt(1 / w.sum()))  # relative to the reference's mean
        off = mean / rl.mean() - 1
        tbest = min(r[2] for r in rows if r[0] == tag and r[1] == spps[-1])
        ratio = '' if tag == 'embrace' else f'{(ce / c_of(tag)) ** 2:.3f}'
        print(f'| {tag} | {c_of(tag):.4f} | {ratio} | {tbest / spps[-1]:.4f} | '
              f'{off * 100:+.3f} % (SE {se * 100:.3f} %) |')


if __name__ == '__main__':
    main()
