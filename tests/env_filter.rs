//! `--env-filter bilinear`: the background of tiny maps seen by camera rays against their
//! bilinear interpolation, computed here straight from SPEC section 3's formulas (texel centres
//! at ((i + ½)/W, (j + ½)/H), periodic across the lat-long seam, across the cube's −Z/+X edge,
//! inside the angular disk), independently of `env/`. Each view crosses the place that needs
//! care: the lat-long seam straight ahead, a cube edge straight ahead, the probe's centre.
//! Only the camera's ray directions are shared with the renderer.

use embrace::accel::{self, Backend};
use embrace::env::{Environment, Filter, Mapping};
use embrace::integrator::{Integrator, Settings, Strategy};
use embrace::sampling::SamplerKind;
use embrace::scene::procedural::{uv_sphere, write_glb, MaterialData, SceneSpec};
use embrace::scene::Scene;
use embrace::Rgb;
use glam::Vec3;
use std::f64::consts::PI;

const SIZE: u32 = 8;

/// A scene seen from the origin towards `target` (vertical field of view `fov` degrees) whose
/// only geometry is a small sphere behind the camera: every camera ray sees the background.
fn view(dir: &std::path::Path, target: Vec3, fov: f32) -> Scene {
    let spec = SceneSpec {
        meshes: vec![uv_sphere(-target.normalize() * 10.0, 0.01, 4, 8, true, 0)],
        materials: vec![MaterialData::phong("grey", [0.5; 3], [0.0; 3], 0.0)],
        camera: Some((Vec3::ZERO, target, fov)),
        environment: None,
    };
    let p = dir.join("view.glb");
    write_glb(&spec, &p).expect("write scene");
    Scene::load(&p).expect("load scene")
}

/// Bilinear interpolation at continuous texel coordinates (px, py) (texel centres at integers)
/// of `at`, which reads texel (i, j) of the four around the point.
fn lerp2(px: f64, py: f64, at: impl Fn(i64, i64) -> Rgb) -> Rgb {
    let (i0, j0) = (px.floor(), py.floor());
    let (tx, ty) = ((px - i0) as f32, (py - j0) as f32);
    let (i0, j0) = (i0 as i64, j0 as i64);
    (at(i0, j0) * (1.0 - tx) + at(i0 + 1, j0) * tx) * (1.0 - ty)
        + (at(i0, j0 + 1) * (1.0 - tx) + at(i0 + 1, j0 + 1) * tx) * ty
}

/// Texel values that differ everywhere, none zero.
fn texels(w: usize, h: usize) -> Vec<Rgb> {
    (0..w * h)
        .map(|i| Rgb::new(1.0 + (i % 5) as f32, 1.0 + ((i * 7) % 11) as f32 * 0.5, 1.0 + (i / w) as f32))
        .collect()
}

/// Renders `scene` under `env` read bilinearly and checks every pixel against the mean of
/// `expect` over an 8×8 grid of points in the pixel, within 4 standard errors of the pixel's
/// mean plus 0.2 % for the grid's quadrature.
fn check(scene: &Scene, env: Environment, expect: impl Fn(Vec3) -> Rgb, what: &str) {
    let env = env.with_filter(Filter::Bilinear).expect("filter");
    let acc = accel::build(scene, Backend::default()).expect("accel");
    let camera = scene.camera(None, 1.0).expect("camera");
    let settings = Settings {
        strategy: Strategy::Mis,
        sampler: SamplerKind::Random,
        seed: 5,
        threads: 2,
        ..Settings::new(camera, SIZE, SIZE, 64)
    };
    let out =
        Integrator::new(scene, acc.as_ref(), &env, settings).expect("integrator").render(&|_, _| {}).expect("render");
    let mut nearest_differs = 0;
    for y in 0..SIZE {
        for x in 0..SIZE {
            let k = 8;
            let mut want = Rgb::ZERO;
            for j in 0..k {
                for i in 0..k {
                    let (px, py) = (x as f32 + (i as f32 + 0.5) / k as f32, y as f32 + (j as f32 + 0.5) / k as f32);
                    want += expect(camera.direction(px, py, SIZE, SIZE));
                }
            }
            want /= (k * k) as f32;
            let got = out.film.at(x, y);
            let se = out.film.variance[(y * SIZE + x) as usize].max(Rgb::ZERO).powf(0.5);
            let tol = se * 4.0 + want * 2e-3 + Rgb::splat(1e-5);
            assert!((got - want).abs().cmple(tol).all(), "{what} pixel ({x},{y}): {got} vs {want} (tol {tol})");
            // The nearest-texel look-up would be a step function: it must differ somewhere.
            let centre = camera.direction(x as f32 + 0.5, y as f32 + 0.5, SIZE, SIZE);
            let plain = env.clone().with_filter(Filter::Nearest).expect("filter").radiance(centre);
            nearest_differs += ((plain - want).abs().max_element() > 0.05) as usize;
        }
    }
    assert!(nearest_differs > 0, "{what}: the view does not tell bilinear from nearest");
}

#[test]
fn latlong_background_across_the_seam() {
    // 4×2 texels looking at −Z, where u wraps from 1 to 0: every pixel mixes columns 3 and 0.
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = view(dir.path(), Vec3::NEG_Z, 60.0);
    let (w, h) = (4usize, 2usize);
    let t = texels(w, h);
    let env = Environment::from_texels(w, h, t.clone(), Mapping::LatLong, 1.0, 0.0).expect("map");
    let expect = |d: Vec3| {
        let (x, y, z) = (d.x as f64, d.y as f64, d.z as f64);
        let u = x.atan2(-z).rem_euclid(2.0 * PI) / (2.0 * PI);
        let v = y.clamp(-1.0, 1.0).acos() / PI;
        lerp2(u * w as f64 - 0.5, v * h as f64 - 0.5, |i, j| {
            t[j.clamp(0, h as i64 - 1) as usize * w + i.rem_euclid(w as i64) as usize]
        })
    };
    check(&scene, env, expect, "latlong seam");
}

#[test]
fn cube_background_across_a_face_edge() {
    // A 3×3-texel-face cross looking at the edge between −Z and +X: texels beyond −Z's right
    // column are +X's left column, same row, and the other way round.
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = view(dir.path(), Vec3::new(1.0, 0.0, -1.0), 30.0);
    let (s, w, h) = (3i64, 12usize, 9usize);
    let t = texels(w, h);
    let env = Environment::from_texels(w, h, t.clone(), Mapping::Cube, 1.0, 0.0).expect("map");
    // Face-local texel (i, j) of −Z (cross cell (1, 1)) or +X (cell (2, 1)), wrapping across
    // their shared edge; rows stay inside the face in this view.
    let texel = |neg_z: bool, i: i64, j: i64| {
        let (col, i) = match (neg_z, i) {
            (true, i) if i >= s => (2, i - s),
            (false, i) if i < 0 => (1, i + s),
            (true, i) => (1, i),
            (false, i) => (2, i),
        };
        assert!((0..s).contains(&j), "row {j} leaves the face");
        t[((s + j) * w as i64 + col * s + i) as usize]
    };
    let expect = |d: Vec3| {
        let (x, y, z) = (d.x as f64, d.y as f64, d.z as f64);
        assert!(z < 0.0 && x > 0.0 && y.abs() < x.max(-z), "{d} outside the two faces");
        let neg_z = -z >= x;
        let (a, b) = if neg_z { (x / -z, y / -z) } else { (z / x, y / x) };
        let sf = s as f64;
        lerp2((a + 1.0) / 2.0 * sf - 0.5, (1.0 - b) / 2.0 * sf - 0.5, |i, j| texel(neg_z, i, j))
    };
    check(&scene, env, expect, "cube edge");
}

#[test]
fn angular_background_at_the_centre() {
    // An 8×8 probe looking at +Z: the four centre texels and their neighbours, all in the disk.
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = view(dir.path(), Vec3::Z, 60.0);
    let n = 8usize;
    let t = texels(n, n);
    let env = Environment::from_texels(n, n, t.clone(), Mapping::Angular, 1.0, 0.0).expect("map");
    let expect = |d: Vec3| {
        let (x, y, z) = (d.x as f64, d.y as f64, d.z as f64);
        let s = x.hypot(y);
        let r = if s > 0.0 { z.clamp(-1.0, 1.0).acos() / (2.0 * PI * s) } else { 0.0 };
        let (u, v) = (0.5 + x * r, 0.5 + y * r);
        lerp2(u * n as f64 - 0.5, (1.0 - v) * n as f64 - 0.5, |i, j| {
            assert!((1..n as i64 - 1).contains(&i) && (1..n as i64 - 1).contains(&j), "({i},{j}) near the rim");
            t[j as usize * n + i as usize]
        })
    };
    check(&scene, env, expect, "angular centre");
}
