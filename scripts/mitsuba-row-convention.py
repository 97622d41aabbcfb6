#!/usr/bin/env python3
"""Mitsuba 3's lat-long row convention against SPEC section 3, in numbers.

Mitsuba 3's `envmap` emitter places image row j at v = j/(H-1) (the first row on the zenith, the last
on the nadir) and interpolates linearly between rows; SPEC section 3 (and embrace) centres row j at
v = (j+0.5)/H and holds the first and last rows constant over the polar caps. Columns agree: both
centre column i at u = (i+0.5)/W, periodic across the seam. Mitsuba therefore sees the same file
stretched by H/(H-1) towards the poles; that is the whole of the offset between the two renderers.

    probe   Mitsuba's emitter evaluated at both candidate row positions, and the irradiance of an
            upward-facing plane: quadrature under each convention against Mitsuba's render.
    scenes  For each peer scene, Mitsuba's foreground mean with the map as given, divided by its
            foreground mean with the map rewritten so that Mitsuba's lookup is SPEC's (the "SPEC
            copy", 2H+1 rows, exact: see spec_copy). Divide a Mitsuba reference by this ratio to
            compare it with embrace. With --embrace BIN, embrace's foreground mean is printed too.
    interior  The lone sphere under the courtyard, on the pixels wholly inside the sphere: a
            noise-free quadrature of SPEC's field against Mitsuba (SPEC copy) and embrace (--embrace).
    copy    Writes the SPEC copy of a lat-long map (IN.exr -> OUT.exr): a Mitsuba 3 reference rendered
            with OUT.exr is a reference for embrace rendering IN.exr.

Run with the Mitsuba peer harness's environment (its env.sh gives mitsuba + numpy):

    source ../shared/peers/mitsuba/env.sh
    python scripts/mitsuba-row-convention.py probe
    python scripts/mitsuba-row-convention.py scenes --peers ../shared/peers/mitsuba \
        --embrace target/release/embrace
    python scripts/mitsuba-row-convention.py copy courtyard.exr courtyard-spec.exr
"""
import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np
import mitsuba as mi
import drjit as dr

LUM = np.array([0.2126, 0.7152, 0.0722])


def spec_copy(img):
    """The H×W image as a (2H+1)×W image whose Mitsuba lookup is SPEC's bilinear lookup of `img`.

    Mitsuba's new row k sits at v = k/(2H). SPEC's field is linear in v between row centres
    (j+0.5)/H = (2j+1)/(2H) and constant over the caps v < 1/(2H) and v > 1 - 1/(2H); every kink is
    on one of the new rows, so linear interpolation between them reproduces it exactly:
    rows r0, r0, (r0+r1)/2, r1, ..., (r_{H-2}+r_{H-1})/2, r_{H-1}, r_{H-1}. Columns are unchanged.
    """
    h = img.shape[0]
    out = np.empty((2 * h + 1,) + img.shape[1:], dtype=np.float32)
    out[1::2] = img
    out[0], out[-1] = img[0], img[-1]
    out[2:-1:2] = 0.5 * (img[:-1] + img[1:])
    return out


def spec_rows(img, v):
    """SPEC's bilinear lookup of the rows of `img` at v (rows only: row means, columns averaged)."""
    h = img.shape[0]
    y = np.clip(v * h - 0.5, 0, h - 1)
    j = np.minimum(np.floor(y).astype(int), h - 2)
    t = y - j
    return (1 - t)[:, None] * img[j] + t[:, None] * img[j + 1]


def mitsuba_rows(img, v):
    """Mitsuba's lookup of the rows of `img` at v: row j at v = j/(H-1), linear in between."""
    h = img.shape[0]
    y = v * (h - 1)
    j = np.minimum(np.floor(y).astype(int), h - 2)
    t = y - j
    return (1 - t)[:, None] * img[j] + t[:, None] * img[j + 1]


def plane_irradiance(rows_of, img):
    """E = ∫ L cos θ dω over the upper hemisphere of an upward normal, for a field that depends on
    v only through rows_of (column means; the φ integral of a periodic linear interpolant is
    2π times the row mean). Midpoint rule on 2^20 intervals in θ: error far below 1e-6."""
    n = 1 << 20
    theta = (np.arange(n) + 0.5) * (0.5 * np.pi / n)
    rows = rows_of(img.mean(axis=1), theta / np.pi)
    w = np.cos(theta) * np.sin(theta) * (0.5 * np.pi / n) * 2 * np.pi
    return (rows * w[:, None]).sum(axis=0)


def test_map(w=16, h=8):
    """A coarse map with strong row and column variation (so the conventions differ by several %)."""
    j, i = np.mgrid[0:h, 0:w]
    r = 1.0 + 3.0 * (j == 1) + 0.5 * j + 0.3 * np.cos(2 * np.pi * (i + 0.5) / w)
    return np.stack([r, 0.8 * r, 0.6 * r + 0.1 * i / w], -1).astype(np.float32)


def probe(args):
    mi.set_variant('scalar_rgb')
    img = test_map()
    h, w = img.shape[:2]
    em = mi.load_dict({'type': 'envmap', 'bitmap': mi.Bitmap(img)})
    print(f'test map {w}x{h}; Mitsuba emitter radiance (R) at column 3, against the file:')
    for j in (0, 1, 4, h - 1):
        out = []
        # (off the pole by 1e-6, where u is defined)
        for v in ((j + 0.5) / h, min(max(j / (h - 1), 1e-6), 1 - 1e-6)):
            u = 3.5 / w
            phi, th = 2 * np.pi * u, np.pi * v
            d = mi.ScalarVector3f(np.sin(phi) * np.sin(th), np.cos(th), -np.cos(phi) * np.sin(th))
            si = dr.zeros(mi.SurfaceInteraction3f)
            si.wi = -d
            out.append(em.eval(si)[0])
        print(f'  row {j}: file {img[j, 3, 0]:.5f}   at SPEC centre v=(j+.5)/H {out[0]:.5f}'
              f'   at v=j/(H-1) {out[1]:.5f}')
    e_spec = plane_irradiance(spec_rows, img) @ LUM
    e_mits = plane_irradiance(mitsuba_rows, img) @ LUM
    e_copy = plane_irradiance(mitsuba_rows, spec_copy(img)) @ LUM
    # Mitsuba's render: an upward unit square, albedo 1, seen from above by an orthographic camera
    # (radiance = E/π); direct light only, so the plane is lit by the map alone.
    mi.set_variant('llvm_ad_rgb')
    dr.set_thread_count(args.threads)

    def render(image, spp=args.spp):
        sc = mi.load_dict({
            'type': 'scene', 'integrator': {'type': 'direct', 'bsdf_samples': 1, 'emitter_samples': 1},
            'env': {'type': 'envmap', 'bitmap': mi.Bitmap(image)},
            'plane': {'type': 'rectangle', 'to_world': mi.ScalarTransform4f().rotate([1, 0, 0], -90),
                      'bsdf': {'type': 'diffuse', 'reflectance': {'type': 'rgb', 'value': 1.0}}},
            'sensor': {'type': 'orthographic',
                       'to_world': mi.ScalarTransform4f().look_at(origin=[0, 5, 0], target=[0, 0, 0],
                                                                  up=[0, 0, -1])
                       @ mi.ScalarTransform4f().scale([0.5, 0.5, 1]),
                       'sampler': {'type': 'independent', 'sample_count': spp},
                       'film': {'type': 'hdrfilm', 'width': 16, 'height': 16, 'rfilter': {'type': 'box'}}}})
        px = np.array(mi.render(sc, spp=spp, seed=7), dtype=np.float64)[..., :3].reshape(-1, 3) @ LUM
        return px.mean() * np.pi, px.std() * np.pi / np.sqrt(px.size)
    m, se = render(img)
    c, sec = render(spec_copy(img))
    print('irradiance (luminance) of an upward plane:')
    print(f'  SPEC quadrature                          {e_spec:.5f}')
    print(f'  Mitsuba-convention quadrature            {e_mits:.5f}   ({100 * (e_mits / e_spec - 1):+.3f} % vs SPEC)')
    print(f'  Mitsuba render, map as given             {m:.5f} ± {se:.5f}   ({100 * (m / e_mits - 1):+.3f} % vs its quadrature)')
    print(f'  SPEC-copy quadrature (Mitsuba lookup)    {e_copy:.5f}   ({100 * (e_copy / e_spec - 1):+.2e} % vs SPEC)')
    print(f'  Mitsuba render, SPEC copy                {c:.5f} ± {sec:.5f}   ({100 * (c / e_spec - 1):+.3f} % vs SPEC)')


def foreground(common, geom, res):
    """Pixels whose camera ray hits the geometry (as the peer harness's equal_time.py decides)."""
    cam = common.CAMERAS[geom]
    ys, xs = np.mgrid[0:res, 0:res] + 0.5
    d = common.camera_ray_dir(cam, xs, ys, res, res)
    o = np.array(cam['origin'])
    b = d @ o
    hit = b * b - (o @ o - 1) > 1e-3
    if geom == 'sphere_plane':
        t = (-1 - o[1]) / np.where(np.abs(d[..., 1]) > 1e-9, d[..., 1], 1e-9)
        p = o + d * t[..., None]
        hit |= (t > 0) & (np.abs(p[..., 0]) < 9.9) & (np.abs(p[..., 2]) < 9.9)
    return hit


def embrace_gltf(common, geom, dst_dir):
    """The peers' glTF with Lambertian materials written as SPEC Phong (as equal_time.py does)."""
    d = json.load(open(os.path.join(common.SCENES, f'{geom}.gltf')))
    for m in d['materials']:
        c = m['pbrMetallicRoughness']['baseColorFactor'][:3]
        m['extras'] = {'phong': {'diffuse': c, 'specular': [0, 0, 0], 'exponent': 1}}
    for b in d['buffers']:
        shutil.copy(os.path.join(common.SCENES, b['uri']), os.path.join(dst_dir, b['uri']))
    path = os.path.join(dst_dir, f'{geom}.gltf')
    json.dump(d, open(path, 'w'))
    return path


def scenes(args):
    sys.path.insert(0, os.path.abspath(args.peers))
    import common
    mi.set_variant('llvm_ad_rgb')
    dr.set_thread_count(args.threads)
    tmp = tempfile.mkdtemp(prefix='row-convention-')
    res = args.res
    todo = [s for s in args.scenes.split(',')]
    print(f'{res}x{res}, Mitsuba multijitter {args.passes} passes x {args.spp} spp per map, same seeds;'
          ' foreground luminance means')
    print('| scene | map | Mitsuba as given | Mitsuba, SPEC copy | ratio - 1 (± s.e.) | embrace (± s.e.) |'
          ' embrace / SPEC copy - 1 |')
    print('|---|---|---|---|---|---|---|')
    for name in todo:
        if name == 'sphere_testmap':
            geom, img, env_file = 'sphere', test_map(), os.path.join(tmp, 'testmap.exr')
            mi.Bitmap(img).write(env_file)
        else:
            geom, env = common.SCENE_DEFS[name]
            env_file = str(common.ROOT / env)
            img = np.array(mi.Bitmap(env_file), dtype=np.float32)[..., :3]
        fg = foreground(common, geom, res)
        means = {}
        for tag, image in (('given', img), ('spec', spec_copy(img))):
            d = common.scene_dict(name if name in common.SCENE_DEFS else 'sphere_env', res, args.spp,
                                  sampler='multijitter')
            d['env'] = {'type': 'envmap', 'bitmap': mi.Bitmap(image)}
            sc = mi.load_dict(d)
            means[tag] = np.array([
                (np.array(mi.render(sc, spp=args.spp, seed=args.seed + p), dtype=np.float64)[..., :3][fg] @ LUM).mean()
                for p in range(args.passes)])
        q = means['given'] / means['spec']
        ratio = means['given'].sum() / means['spec'].sum()
        se_q = q.std(ddof=1) / math.sqrt(len(q))
        ref = means['spec'].mean()
        e_txt, c_txt = '', ''
        if args.embrace:
            gl = embrace_gltf(common, geom, tmp)
            em = []
            for seed in range(args.embrace_seeds):
                out = os.path.join(tmp, 'e.exr')
                subprocess.run([args.embrace, 'render', gl, '-o', out, '--width', str(res), '--height', str(res),
                                '--spp', str(args.embrace_spp), '--max-depth', '64', '--seed', str(seed),
                                '--threads', str(args.threads), '--quiet', '--env', env_file,
                                '--env-mapping', 'latlong'], check=True, capture_output=True)
                em.append((np.array(mi.Bitmap(out), dtype=np.float64)[..., :3][fg] @ LUM).mean())
            em = np.array(em)
            se_e = em.std(ddof=1) / math.sqrt(len(em)) if len(em) > 1 else float('nan')
            e_txt = f'{em.mean():.5f} ± {se_e:.5f}'
            se_r = means['spec'].std(ddof=1) / math.sqrt(args.passes)
            c_txt = f'{100 * (em.mean() / ref - 1):+.3f} % ± {100 * math.hypot(se_e, se_r) / ref:.3f}'
        print(f'| {name} | {os.path.basename(env_file)} | {means["given"].mean():.5f} | {ref:.5f} | '
              f'{100 * (ratio - 1):+.3f} % ± {100 * se_q:.3f} | {e_txt} | {c_txt} |', flush=True)


def interior(args):
    """SPEC's foreground mean over the pixels wholly inside the unit sphere (scene sphere_env):
    mean over pixels of 0.8/π·E(n), E(n) = ∫ L(ω) max(0, n·ω) dω, as ∫ L(ω) K(ω) dω with
    K(ω) = Σ_p max(0, n_p·ω) tabulated on a 512×256 grid (K is smooth: bilinear interpolation of
    it errs by ~2e-5) and L SPEC's bilinear field at 4×4 points a texel; 2×2 points a pixel on the
    analytic sphere (the mesh's interpolated normals are radial at its hit points)."""
    sys.path.insert(0, os.path.abspath(args.peers))
    import common
    mi.set_variant('scalar_rgb')
    env_file = str(common.ROOT / common.SCENE_DEFS['sphere_env'][1])
    rgb = np.array(mi.Bitmap(env_file), dtype=np.float32)[..., :3]
    lum = rgb.astype(np.float64) @ LUM
    h, w = lum.shape

    def bilinear(tab, u, v):
        th, tw = tab.shape
        x, y = u * tw - 0.5, np.clip(v * th - 0.5, 0, th - 1)
        i0 = np.floor(x).astype(int)
        tx = x - i0
        i0 %= tw
        i1 = (i0 + 1) % tw
        j0 = np.minimum(np.floor(y).astype(int), th - 2)
        ty = y - j0
        return ((1 - ty) * ((1 - tx) * tab[j0, i0] + tx * tab[j0, i1])
                + ty * ((1 - tx) * tab[j0 + 1, i0] + tx * tab[j0 + 1, i1]))
    res, cam = args.res, common.CAMERAS['sphere']
    o = np.array(cam['origin'])

    def hits(x, y):
        d = common.camera_ray_dir(cam, x, y, res, res)
        b = d @ o
        return b * b - (o @ o - 1) > 2e-2
    ys, xs = np.mgrid[0:res, 0:res] + 0.5
    inside = hits(xs - .5, ys - .5) & hits(xs + .5, ys - .5) & hits(xs - .5, ys + .5) & hits(xs + .5, ys + .5)
    fy, fx = np.nonzero(inside)
    sub = np.array([0.25, 0.75])
    px = (fx[:, None, None] + sub[None, None, :] + 0 * sub[None, :, None]).ravel()
    py = (fy[:, None, None] + sub[None, :, None] + 0 * sub[None, None, :]).ravel()
    d = common.camera_ray_dir(cam, px, py, res, res)
    b = d @ o
    t = -b - np.sqrt(b * b - (o @ o - 1))
    n = (o + d * t[:, None]).astype(np.float32)
    gw, gh = 512, 256
    gu, gv = np.meshgrid((np.arange(gw) + 0.5) / gw, (np.arange(gh) + 0.5) / gh)
    g = common.uv_to_dir(np.stack([gu, gv], -1)).reshape(-1, 3).astype(np.float32)
    k = np.concatenate([np.maximum(g[s:s + 1024] @ n.T, 0).sum(1) for s in range(0, len(g), 1024)])
    k = k.reshape(gh, gw).astype(np.float64)
    q, tot = 4, 0.0
    qu, qv = (np.arange(w * q) + 0.5) / (w * q), (np.arange(h * q) + 0.5) / (h * q)
    for s in range(0, len(qv), 256):
        v2, u2 = np.meshgrid(qv[s:s + 256], qu, indexing='ij')
        tot += (bilinear(lum, u2, v2) * bilinear(k, u2, v2) * 2 * np.pi ** 2 * np.sin(np.pi * v2)).sum()
    exact = common.SPHERE_ALBEDO / np.pi * tot / (w * q * h * q) / len(n)
    print(f'{inside.sum()} pixels wholly inside the sphere at {res}x{res}; SPEC quadrature {exact:.6f}')
    mi.set_variant('llvm_ad_rgb')
    dr.set_thread_count(args.threads)
    dct = common.scene_dict('sphere_env', res, args.spp, sampler='multijitter')
    dct['env'] = {'type': 'envmap', 'bitmap': mi.Bitmap(spec_copy(rgb))}
    sc = mi.load_dict(dct)
    m = np.array([(np.array(mi.render(sc, spp=args.spp, seed=args.seed + p), dtype=np.float64)[..., :3][inside]
                   @ LUM).mean() for p in range(args.passes)])
    print(f'  Mitsuba, SPEC copy ({args.passes} x {args.spp} spp): {100 * (m.mean() / exact - 1):+.3f} %'
          f' ± {100 * m.std(ddof=1) / math.sqrt(len(m)) / exact:.3f}')
    if args.embrace:
        tmp = tempfile.mkdtemp(prefix='row-convention-')
        gl, out, e = embrace_gltf(common, 'sphere', tmp), os.path.join(tmp, 'e.exr'), []
        for seed in range(args.embrace_seeds):
            subprocess.run([args.embrace, 'render', gl, '-o', out, '--width', str(res), '--height', str(res),
                            '--spp', str(args.embrace_spp), '--max-depth', '64', '--seed', str(seed),
                            '--threads', str(args.threads), '--quiet', '--env', env_file,
                            '--env-mapping', 'latlong'], check=True, capture_output=True)
            e.append((np.array(mi.Bitmap(out), dtype=np.float64)[..., :3][inside] @ LUM).mean())
        e = np.array(e)
        print(f'  embrace ({args.embrace_seeds} x {args.embrace_spp} spp): {100 * (e.mean() / exact - 1):+.3f} %'
              f' ± {100 * e.std(ddof=1) / math.sqrt(len(e)) / exact:.3f}')


ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument('what', choices=['probe', 'scenes', 'interior', 'copy'])
ap.add_argument('files', nargs='*', help='copy: IN.exr OUT.exr')
ap.add_argument('--peers', default='../shared/peers/mitsuba', help="the Mitsuba peer harness's folder")
ap.add_argument('--scenes', default='sphere_testmap,sphere_env,sphere_plane_env,sphere_sun,sphere_plane_sun,furnace')
ap.add_argument('--res', type=int, default=128)
ap.add_argument('--spp', type=int, default=256, help='Mitsuba samples per pixel per pass (probe: in all)')
ap.add_argument('--passes', type=int, default=4)
ap.add_argument('--seed', type=int, default=100, help="Mitsuba's seed of the first pass")
ap.add_argument('--embrace', default='', help='an embrace binary; its foreground mean is printed too')
ap.add_argument('--embrace-spp', type=int, default=256)
ap.add_argument('--embrace-seeds', type=int, default=3)
ap.add_argument('--threads', type=int, default=2)
a = ap.parse_args()
if a.what == 'probe':
    probe(a)
elif a.what == 'scenes':
    scenes(a)
elif a.what == 'interior':
    interior(a)
else:
    if len(a.files) != 2:
        ap.error('copy takes IN.exr OUT.exr')
    mi.set_variant('scalar_rgb')
    src = np.array(mi.Bitmap(a.files[0]), dtype=np.float32)[..., :3]
    mi.Bitmap(spec_copy(src)).write(a.files[1])
    print(f'{a.files[1]}: {src.shape[1]}x{2 * src.shape[0] + 1}, Mitsuba lookup = SPEC lookup of {a.files[0]}')
