//! The stability suite (issue 6): the cases where a sampling method fails, each failure asserted
//! quantitatively, and the robust method asserted to stay bounded. See `docs/stability.md` for the
//! variance argument behind every case and the figures the thresholds come from.
//!
//! Run: `cargo test --features obvhs --test stability` (`-- --nocapture` prints the figures).
//!
//! Scenes are generated in a tempdir. Most use a square diffuse or Phong plane seen from above: its
//! normal is the same everywhere and the environment is infinitely far, so each pixel's exact value
//! depends only on the camera ray's direction and can be written down (analytic references).

use std::f64::consts::PI;

use embrace::accel::{self, Accel, Backend};
use embrace::env::{Environment, Mapping};
use embrace::integrator::{Integrator, Rendered, Settings, Strategy};
use embrace::sampling::study::{measure_rejection_efficiency, rejection_sample, PowerDensity};
use embrace::sampling::SamplerKind;
use embrace::scene::procedural::{ground, uv_sphere, write_glb, MaterialData, MeshData, SceneSpec};
use embrace::scene::{Camera, Scene};
use embrace::{luminance, Rgb};
use glam::Vec3;
use rand_core::{RngCore, SeedableRng};

/// `../shared/assets/<rel>` when present (as `tests/common` does; that module is not shared here
/// to keep this suite self-contained).
fn asset(rel: &str) -> Option<std::path::PathBuf> {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets").join(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("note: asset {} is absent; its sub-case is skipped", p.display());
        None
    }
}

/// The strategies every case runs: `product` (resampled map and BRDF candidates) is held to what
/// `mis` is held to, within 2× of the better of bsdf and env where one of them fails.
const EVERY_STRATEGY: [Strategy; 4] = [Strategy::Bsdf, Strategy::Env, Strategy::Mis, Strategy::Product];

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

/// Writes `spec` to a tempdir and loads it; the tempdir is returned so that it outlives the scene.
fn load(spec: &SceneSpec) -> (tempfile::TempDir, Scene) {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("scene.glb");
    write_glb(spec, &path).expect("write scene");
    let scene = Scene::load(&path).expect("load scene");
    (dir, scene)
}

/// One material on a square of half-side `half` in the plane y = 0 (normal +Y), seen by a camera
/// at `eye` looking at `target` with a vertical field of view `fov` degrees.
fn plane(material: MaterialData, half: f32, eye: Vec3, target: Vec3, fov: f32) -> (tempfile::TempDir, Scene) {
    load(&SceneSpec {
        meshes: vec![ground(Vec3::ZERO, half, 0)],
        materials: vec![material],
        camera: Some((eye, target, fov)),
        environment: None,
    })
}

/// The plane of [`plane`] seen straight down from (0, 2, 0) with a 40° field of view: every pixel
/// sees the plane (the image's corners reach 1.03 < 1.5 from the centre).
fn plane_from_above(material: MaterialData) -> (tempfile::TempDir, Scene) {
    plane(material, 1.5, Vec3::new(0.0, 2.0, 0.0), Vec3::ZERO, 40.0)
}

fn settings(scene: &Scene, size: u32, spp: u32, strategy: Strategy, sampler: SamplerKind, seed: u64) -> Settings {
    let camera = scene.camera(None, 1.0).expect("camera");
    Settings { strategy, sampler, seed, threads: 2, ..Settings::new(camera, size, size, spp) }
}

/// Renders and asserts what must hold for every image of this suite: no invalid sample, every
/// pixel and variance finite and non-negative.
fn render(scene: &Scene, acc: &dyn Accel, env: &Environment, s: Settings) -> Rendered {
    let what = format!("{} / {} spp / {}", s.strategy.name(), s.spp, acc.name());
    let out = Integrator::new(scene, acc, env, s).expect("integrator").render(&|_, _| {}).expect("render");
    assert_eq!(out.invalid_samples, 0, "{what}: {} non-finite samples", out.invalid_samples);
    for (k, (p, v)) in out.film.pixels.iter().zip(&out.film.variance).enumerate() {
        assert!(p.is_finite() && v.is_finite(), "{what}: pixel {k} = {p}, variance {v}");
        assert!(p.min_element() >= 0.0 && v.min_element() >= 0.0, "{what}: pixel {k} = {p}, variance {v}");
    }
    out
}

/// [`render`] with `threads: 2`, then again with `threads: 1`: the two must agree to the bit
/// (case 6, determinism) in pixels, variances and ray counts.
fn render_checked(scene: &Scene, acc: &dyn Accel, env: &Environment, s: Settings) -> Rendered {
    let two = render(scene, acc, env, Settings { threads: 2, ..s.clone() });
    let one = render(scene, acc, env, Settings { threads: 1, ..s.clone() });
    let bits = |f: &embrace::film::Film| -> Vec<u32> {
        f.pixels.iter().chain(&f.variance).flat_map(|p| p.to_array().map(f32::to_bits)).collect()
    };
    assert!(
        bits(&one.film) == bits(&two.film),
        "{} / {} spp / {}: threads 1 and 2 give different images",
        s.strategy.name(),
        s.spp,
        acc.name()
    );
    assert_eq!(one.rays, two.rays, "threads 1 and 2 trace different rays");
    two
}

/// A lat-long map whose texels are `f` at the texel centres (SPEC section 3's direction formula).
fn latlong(w: usize, h: usize, f: impl Fn(Vec3) -> Rgb) -> (Vec<Rgb>, Environment) {
    let mut texels = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let phi = 2.0 * std::f32::consts::PI * (x as f32 + 0.5) / w as f32;
            let theta = std::f32::consts::PI * (y as f32 + 0.5) / h as f32;
            texels.push(f(Vec3::new(phi.sin() * theta.sin(), theta.cos(), -phi.cos() * theta.sin())));
        }
    }
    let env = Environment::from_texels(w, h, texels.clone(), Mapping::LatLong, 1.0, 0.0).expect("map");
    (texels, env)
}

/// Luminance irradiance ∫ Y(L) max(0, ω·Y) dω on a +Y-facing plane under a nearest-texel lat-long
/// map, exactly: the texels of row y (polar angles θ0..θ1, H even so the horizon is a row edge)
/// each contribute Y·(2π/W)·(sin²θ1 − sin²θ0)/2.
fn plane_irradiance(w: usize, h: usize, texels: &[Rgb]) -> f64 {
    assert!(h.is_multiple_of(2));
    let mut e = 0.0;
    for y in 0..h / 2 {
        let (t0, t1) = (PI * y as f64 / h as f64, PI * (y + 1) as f64 / h as f64);
        let k = 2.0 * PI / w as f64 * (t1.sin().powi(2) - t0.sin().powi(2)) / 2.0;
        e += texels[y * w..(y + 1) * w].iter().map(|&t| luminance(t) as f64).sum::<f64>() * k;
    }
    e
}

/// Relative MSE on luminance: mean over pixels of (x − ref)² / (ref² + ε), ε = 10⁻³·mean(ref)²
/// (so that a black reference pixel cannot dominate).
fn rel_mse(img: &[Rgb], reference: &[f64]) -> f64 {
    let mean = reference.iter().sum::<f64>() / reference.len() as f64;
    let eps = 1e-3 * mean * mean;
    img.iter().zip(reference).map(|(a, &b)| (luminance(*a) as f64 - b).powi(2) / (b * b + eps)).sum::<f64>()
        / img.len() as f64
}

/// The average over pixel (x, y) of `f(camera ray direction)`, on an 8×8 grid of sub-pixel points
/// (the pixel's exact expectation where `f` is the value a ray direction receives).
fn pixel_average(cam: &Camera, size: u32, x: u32, y: u32, f: impl Fn(Vec3) -> f64) -> f64 {
    let mut s = 0.0;
    for j in 0..8 {
        for i in 0..8 {
            let (px, py) = (x as f32 + (i as f32 + 0.5) / 8.0, y as f32 + (j as f32 + 0.5) / 8.0);
            s += f(cam.direction(px, py, size, size));
        }
    }
    s / 64.0
}

/// The four corners' ray directions of pixel (x, y).
fn corners(cam: &Camera, size: u32, x: u32, y: u32) -> [Vec3; 4] {
    let (x, y) = (x as f32, y as f32);
    [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)].map(|(i, j)| cam.direction(x + i, y + j, size, size))
}

/// Checks a render against exact per-pixel expectations (per channel; `None` = not checked).
/// Each channel's mean over the checked pixels must lie within 4 pooled standard errors of the
/// expected mean (pixels are independent, so their variances add). With `per_pixel`, every pixel
/// must also lie within 6 of its own standard errors; that needs a per-pixel variance estimate
/// that is reliable, i.e. an estimator without rare large samples at the spp used. `slack`
/// (relative) absorbs f32 rounding where an estimator has zero variance. Returns the worst
/// channel's pooled z-score.
fn check_exact(
    what: &str,
    out: &Rendered,
    expected: impl Fn(u32, u32) -> Option<Rgb>,
    per_pixel: bool,
    slack: f64,
) -> f64 {
    let f = &out.film;
    let (mut diff, mut var, mut size, mut n, mut worst) = ([0.0f64; 3], [0.0f64; 3], [0.0f64; 3], 0usize, 0.0f64);
    for y in 0..f.height {
        for x in 0..f.width {
            let Some(e) = expected(x, y) else { continue };
            let k = (y * f.width + x) as usize;
            n += 1;
            for c in 0..3 {
                let (v, s2, ec) = (f.pixels[k][c] as f64, f.variance[k][c] as f64, e[c] as f64);
                let tol = 6.0 * s2.sqrt() + slack * ec.abs() + 1e-7;
                worst = worst.max((v - ec).abs() / tol * 6.0);
                assert!(
                    !per_pixel || (v - ec).abs() <= tol,
                    "{what}: pixel ({x}, {y}) channel {c} = {v}, expected {ec} ± {tol}"
                );
                diff[c] += v - ec;
                var[c] += s2;
                size[c] += ec.abs();
            }
        }
    }
    assert!(n > 0, "{what}: no pixel checked");
    let mut z_worst = 0.0f64;
    for c in 0..3 {
        let tol = 4.0 * var[c].sqrt() + slack * size[c] + 1e-7 * n as f64;
        assert!(diff[c].abs() <= tol, "{what}: channel {c}: mean error {:.3e} over {n} pixels", diff[c] / n as f64);
        if var[c] > 0.0 {
            z_worst = if (diff[c] / var[c].sqrt()).abs() > z_worst.abs() { diff[c] / var[c].sqrt() } else { z_worst };
        }
    }
    eprintln!(
        "{what}: mean error {:+.3e} ({z_worst:+.2} σ pooled, worst channel), worst pixel {worst:.2} σ{}",
        diff[1] / n as f64,
        if per_pixel { "" } else { " (not asserted)" }
    );
    z_worst
}

/// Renders at seeds 0..4 with `random`; seed 0's render is also checked for invalid samples.
fn seed_renders(
    scene: &Scene,
    acc: &dyn Accel,
    env: &Environment,
    size: u32,
    spp: u32,
    strategy: Strategy,
) -> Vec<Rendered> {
    (0..4)
        .map(|seed| {
            let s = settings(scene, size, spp, strategy, SamplerKind::Random, seed);
            if seed == 0 {
                render_checked(scene, acc, env, s)
            } else {
                render(scene, acc, env, s)
            }
        })
        .collect()
}

/// Mean over `outs` of the relative MSE against `reference`, printed with each render's.
fn mean_rel_mse(what: &str, strategy: Strategy, outs: &[Rendered], reference: &[f64]) -> f64 {
    let e: Vec<f64> = outs.iter().map(|o| rel_mse(&o.film.pixels, reference)).collect();
    let mean = e.iter().sum::<f64>() / e.len() as f64;
    let per_seed: Vec<String> = e.iter().map(|v| format!("{v:.3e}")).collect();
    eprintln!("{what} {:<4} relMSE per seed [{}], mean {mean:.4e}", strategy.name(), per_seed.join(", "));
    mean
}

// ---------------------------------------------------------------------------------------------
// Case 1: a small intense light on a diffuse surface (BRDF sampling fails)
// ---------------------------------------------------------------------------------------------

/// The strategies' relative MSE at 16 spp (mean of 4 seeds, 32×32 pixels) for a diffuse plane seen
/// from above under a lat-long map, against the analytic irradiance; asserts that env and mis are
/// unbiased on the way (pooled mean within 4σ). Returns [bsdf, env, mis, product].
fn plane_strategy_errors(what: &str, w: usize, h: usize, texels: Vec<Rgb>) -> [f64; 4] {
    let rho = 0.8;
    let reference = rho as f64 / PI * plane_irradiance(w, h, &texels);
    let env = Environment::from_texels(w, h, texels, Mapping::LatLong, 1.0, 0.0).expect("map");
    let (_dir, scene) = plane_from_above(MaterialData::phong("diffuse", [rho; 3], [0.0; 3], 0.0));
    let acc = accel::build(&scene, Backend::default()).expect("accel");
    let (size, spp) = (32, 16);
    let reference = vec![reference; (size * size) as usize];
    let mut err = [0.0; 4];
    for (i, strategy) in EVERY_STRATEGY.into_iter().enumerate() {
        let outs = seed_renders(&scene, acc.as_ref(), &env, size, spp, strategy);
        if strategy != Strategy::Bsdf {
            // 16 spp with 1 % of samples below the horizon (worth 0): the per-pixel variance
            // estimate is unreliable, the pooled one is not.
            let r = Rgb::splat(reference[0] as f32);
            check_exact(&format!("{what} {}", strategy.name()), &outs[0], |_, _| Some(r), false, 0.0);
        }
        err[i] = mean_rel_mse(what, strategy, &outs, &reference);
    }
    let [bsdf, env_, mis, product] = err;
    eprintln!(
        "{what} ratios: bsdf/env {:.1}, mis/min(bsdf, env) {:.3}, product/min(bsdf, env) {:.3}",
        bsdf / env_,
        mis / bsdf.min(env_),
        product / bsdf.min(env_)
    );
    err
}

/// The fraction of a lat-long map's power (luminance × solid angle) carried by its brightest
/// texels (by radiance) that together cover at most `area` of the sphere.
fn power_within_area(w: usize, h: usize, texels: &[Rgb], area: f64) -> f64 {
    let omega =
        |y: usize| 2.0 * PI / w as f64 * ((PI * y as f64 / h as f64).cos() - (PI * (y + 1) as f64 / h as f64).cos());
    let mut by_radiance: Vec<(f64, f64)> = (0..w * h).map(|i| (luminance(texels[i]) as f64, omega(i / w))).collect();
    let total: f64 = by_radiance.iter().map(|t| t.0 * t.1).sum();
    by_radiance.sort_by(|a, b| b.0.total_cmp(&a.0));
    let (mut covered, mut power) = (0.0, 0.0);
    for (y, o) in by_radiance {
        if covered + o > area * 4.0 * PI {
            break;
        }
        covered += o;
        power += y * o;
    }
    power / total
}

#[test]
fn case1_small_intense_light_defeats_bsdf_sampling() {
    // 256×128 map: grey 0.02 everywhere, one 2×2 cluster of 5600 at polar angle ≈ 57°.
    let (w, h) = (256, 128);
    let mut texels = vec![Rgb::splat(0.02); w * h];
    for y in 40..42 {
        for x in 64..66 {
            texels[y * w + x] = Rgb::splat(5600.0);
        }
    }
    let mut cases = vec![("case 1 synthetic", w, h, texels)];
    // The shared test map, when present: a single small spot.
    if let Some(path) = asset("hdri/tests/spot1Lux.hdr") {
        let img = embrace::env::load::read_image(&path).expect("spot1Lux.hdr");
        cases.push(("case 1 spot1Lux", img.width, img.height, img.texels));
    }
    for (what, w, h, texels) in cases {
        // The premise: the brightest 0.1 % of the sphere carries nearly all of the power.
        let power = power_within_area(w, h, &texels, 1e-3);
        eprintln!("{what}: {:.2} % of the power in the brightest 0.1 % of the sphere", 100.0 * power);
        assert!(power > 0.95, "{what}: the light is not small ({:.1} % of the power in 0.1 %)", 100.0 * power);
        let [bsdf, env, mis, product] = plane_strategy_errors(what, w, h, texels);
        assert!(bsdf >= 10.0 * env, "{what}: bsdf relMSE {bsdf:.3e} is not 10× env's {env:.3e}");
        let best = bsdf.min(env);
        assert!(mis <= 2.0 * best, "{what}: mis relMSE {mis:.3e} is not within 2× of the better {best:.3e}");
        assert!(product <= 2.0 * best, "{what}: product relMSE {product:.3e} is not within 2× of {best:.3e}");
    }
}

// ---------------------------------------------------------------------------------------------
// Case 2: a near-mirror Phong lobe under a smooth map (environment sampling fails)
// ---------------------------------------------------------------------------------------------

#[test]
fn case2_near_mirror_defeats_env_sampling() {
    let (_texels, env) = latlong(64, 32, |d| {
        Rgb::new(0.6 + 0.3 * d.y, 0.7 + 0.2 * d.y + 0.1 * d.x, 0.9 + 0.1 * d.y - 0.1 * d.z).max(Rgb::splat(0.05))
    });
    let (_dir, scene) =
        plane(MaterialData::phong("mirror", [0.0; 3], [0.9; 3], 1e4), 20.0, Vec3::new(0.0, 1.0, 2.0), Vec3::ZERO, 40.0);
    let acc = accel::build(&scene, Backend::default()).expect("accel");
    let (size, spp) = (32, 16);
    let reference =
        render(&scene, acc.as_ref(), &env, settings(&scene, size, 1024, Strategy::Bsdf, SamplerKind::Random, 1000));
    let reference: Vec<f64> = reference.film.pixels.iter().map(|&p| luminance(p) as f64).collect();
    let mut err = Vec::new();
    for strategy in EVERY_STRATEGY {
        let outs = seed_renders(&scene, acc.as_ref(), &env, size, spp, strategy);
        err.push(mean_rel_mse("case 2", strategy, &outs, &reference));
    }
    let (bsdf, env_, mis, product) = (err[0], err[1], err[2], err[3]);
    let best = bsdf.min(env_);
    eprintln!(
        "case 2 ratios: env/bsdf {:.1}, mis/min {:.3}, product/min {:.3}",
        env_ / bsdf,
        mis / best,
        product / best
    );
    assert!(env_ >= 10.0 * bsdf, "env relMSE {env_:.3e} is not 10× bsdf's {bsdf:.3e}");
    assert!(mis <= 2.0 * best, "mis relMSE {mis:.3e} is not within 2× of the better {best:.3e}");
    assert!(product <= 2.0 * best, "product relMSE {product:.3e} is not within 2× of the better {best:.3e}");
}

// ---------------------------------------------------------------------------------------------
// Case 3: rejection sampling of a sharply peaked pdf
// ---------------------------------------------------------------------------------------------

/// Counts the 64-bit draws taken from the generator it wraps.
struct Counting<R>(R, u64);

impl<R: RngCore> RngCore for Counting<R> {
    fn next_u32(&mut self) -> u32 {
        self.1 += 1;
        self.0.next_u32()
    }
    fn next_u64(&mut self) -> u64 {
        self.1 += 1;
        self.0.next_u64()
    }
    fn fill_bytes(&mut self, dest: &mut [u8]) {
        self.1 += 1;
        self.0.fill_bytes(dest)
    }
    fn try_fill_bytes(&mut self, dest: &mut [u8]) -> Result<(), rand_core::Error> {
        self.1 += 1;
        self.0.try_fill_bytes(dest)
    }
}

#[test]
fn case3_rejection_sampling_of_a_peaked_pdf_is_inefficient() {
    // p(x) = (k+1) x^k on [0, 1], k = 999: its maximum is k+1 = 1000, so the box [0,1]×[0,1000]
    // has area 1000 and the expected efficiency is ∫p / area = 1/1000.
    let k = 999.0f32;
    let pdf = |x: f32| (k + 1.0) * x.powf(k);
    let max = k + 1.0;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(6);
    let eff = measure_rejection_efficiency(pdf, 0.0, 1.0, max, 2_000_000, &mut rng).expect("box");
    let (e, se) = (eff.efficiency(), eff.std_error());
    eprintln!("case 3 efficiency {e:.5} ± {se:.5} (expected {:.5})", 1.0 / max as f64);
    assert!(e + 6.0 * se < 0.01, "efficiency {e} ± {se} is not below 1 %");
    assert!((e - 1.0 / max as f64).abs() < 5.0 * se, "efficiency {e} ± {se} is not 1/(k+1)");

    // Both methods draw from the same density: compare the sample means with E[x] = (k+1)/(k+2),
    // Var[x] = (k+1)/((k+2)²(k+3)).
    let n = 2000;
    let mean_x = (k as f64 + 1.0) / (k as f64 + 2.0);
    let sd_x = ((k as f64 + 1.0) / ((k as f64 + 2.0).powi(2) * (k as f64 + 3.0))).sqrt();
    let mut rej = Counting(rand_pcg::Pcg64::seed_from_u64(7), 0);
    let mut tries = 0u64;
    let mut sum = 0.0;
    for _ in 0..n {
        let (x, t) = rejection_sample(pdf, 0.0, 1.0, max, &mut rej).expect("sample");
        tries += t as u64;
        sum += x as f64;
    }
    let rej_mean = sum / n as f64;
    let power = PowerDensity::new(k, 0.0, 1.0).expect("density");
    let mut inv = Counting(rand_pcg::Pcg64::seed_from_u64(8), 0);
    let mut sum = 0.0;
    for _ in 0..n {
        // One uniform in [0, 1) per sample, from the top 24 bits of one draw.
        let u = (inv.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
        sum += power.sample(u).0 as f64;
    }
    let inv_mean = sum / n as f64;
    let se_mean = sd_x / (n as f64).sqrt();
    eprintln!(
        "case 3 rejection: {:.1} tries, {:.1} uniforms per sample, mean {rej_mean:.6}; transformation: {:.2} uniforms per sample, mean {inv_mean:.6}; exact {mean_x:.6} ± {se_mean:.6}",
        tries as f64 / n as f64,
        rej.1 as f64 / n as f64,
        inv.1 as f64 / n as f64
    );
    assert!((rej_mean - mean_x).abs() < 5.0 * se_mean && (inv_mean - mean_x).abs() < 5.0 * se_mean);
    assert_eq!(inv.1, n as u64, "the transformation method takes one uniform per sample");
    // Two uniforms per try; the number of tries per sample is geometric with mean 1/e = 1000
    // (sd ≈ 1000/√2000 ≈ 22 for the mean over 2000 samples).
    assert_eq!(rej.1, 2 * tries);
    assert!(rej.1 as f64 / n as f64 > 1800.0, "rejection used {} uniforms per sample", rej.1 as f64 / n as f64);
}

// ---------------------------------------------------------------------------------------------
// Case 4: quasi-Monte Carlo without per-pixel randomisation
// ---------------------------------------------------------------------------------------------

/// Pearson correlation of the error between horizontally and vertically adjacent pixels, over the
/// pairs where both pixels are in `mask`; also the number of pairs.
fn neighbour_correlation(err: &[f64], mask: &[bool], w: usize) -> (f64, usize) {
    let h = err.len() / w;
    let mut pairs = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let k = y * w + x;
            if x + 1 < w && mask[k] && mask[k + 1] {
                pairs.push((err[k], err[k + 1]));
            }
            if y + 1 < h && mask[k] && mask[k + w] {
                pairs.push((err[k], err[k + w]));
            }
        }
    }
    let n = pairs.len() as f64;
    let (ma, mb) = (pairs.iter().map(|p| p.0).sum::<f64>() / n, pairs.iter().map(|p| p.1).sum::<f64>() / n);
    let cov: f64 = pairs.iter().map(|p| (p.0 - ma) * (p.1 - mb)).sum();
    let va: f64 = pairs.iter().map(|p| (p.0 - ma).powi(2)).sum();
    let vb: f64 = pairs.iter().map(|p| (p.1 - mb).powi(2)).sum();
    (cov / (va * vb).sqrt(), pairs.len())
}

#[test]
fn case4_unscrambled_qmc_gives_structured_error() {
    // A smooth diffuse sphere filling most of the frame under a sky with a bright blob.
    let (_texels, env) = latlong(64, 32, |d| {
        let c = d.dot(Vec3::new(0.5, 0.5, 0.7).normalize());
        let glow = if c > 0.9 { 20.0 * (c - 0.9) / 0.1 } else { 0.0 };
        Rgb::new(0.4 + 0.3 * d.y, 0.5 + 0.2 * d.x, 0.6 - 0.2 * d.z).max(Rgb::ZERO) + Rgb::new(1.0, 0.8, 0.6) * glow
    });
    let (_dir, scene) = load(&SceneSpec {
        meshes: vec![uv_sphere(Vec3::ZERO, 1.0, 32, 64, true, 0)],
        materials: vec![MaterialData::phong("diffuse", [0.7; 3], [0.0; 3], 0.0)],
        camera: Some((Vec3::new(0.0, 0.0, 2.6), Vec3::ZERO, 40.0)),
        environment: None,
    });
    let acc = accel::build(&scene, Backend::default()).expect("accel");
    let size = 32;
    let cam = scene.camera(None, 1.0).expect("camera");
    // Interior pixels: all four corners' rays hit the sphere (convex, so the whole pixel does).
    let mask: Vec<bool> = (0..size * size)
        .map(|k| {
            corners(&cam, size, k % size, k / size)
                .iter()
                .all(|&d| acc.intersect(&embrace::accel::Ray::new(cam.position, d)).is_some())
        })
        .collect();
    let reference =
        render(&scene, acc.as_ref(), &env, settings(&scene, size, 1024, Strategy::Mis, SamplerKind::Sobol, 77));
    for sampler in [SamplerKind::Sobol, SamplerKind::Halton] {
        for spp in [4, 16] {
            let (mut corr, mut rmse, mut pairs) = ([0.0; 2], [0.0; 2], 0);
            for (i, scramble) in [false, true].into_iter().enumerate() {
                let s = Settings { scramble, ..settings(&scene, size, spp, Strategy::Mis, sampler, 0) };
                let out = render_checked(&scene, acc.as_ref(), &env, s);
                let err: Vec<f64> = out
                    .film
                    .pixels
                    .iter()
                    .zip(&reference.film.pixels)
                    .map(|(a, b)| luminance(*a) as f64 - luminance(*b) as f64)
                    .collect();
                (corr[i], pairs) = neighbour_correlation(&err, &mask, size as usize);
                let inside: Vec<f64> = err.iter().zip(&mask).filter(|p| *p.1).map(|p| *p.0).collect();
                rmse[i] = (inside.iter().map(|e| e * e).sum::<f64>() / inside.len() as f64).sqrt();
            }
            // Without structure the sample correlation of `pairs` pairs has a standard error of
            // about 1/√pairs; the bound is 5 of those.
            let null = 5.0 / (pairs as f64).sqrt();
            eprintln!(
                "case 4 {sampler} {spp} spp: neighbour error correlation unscrambled {:.3}, scrambled {:.3} (bound ±{null:.3}, {pairs} pairs); RMSE {:.4} vs {:.4}",
                corr[0], corr[1], rmse[0], rmse[1]
            );
            assert!(
                corr[0] > 0.5,
                "{sampler} {spp} spp unscrambled: error correlation {:.3} is not structured",
                corr[0]
            );
            assert!(
                corr[1].abs() < null,
                "{sampler} {spp} spp scrambled: error correlation {:.3} is structured",
                corr[1]
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Case 5: numerical extremes
// ---------------------------------------------------------------------------------------------

/// Size and spp of the case-5 renders: 64 spp keeps the per-pixel variance estimate reliable
/// enough for a 6σ per-pixel bound.
const EXTREME_SIZE: u32 = 32;
const EXTREME_SPP: u32 = 64;

fn extreme(scene: &Scene, acc: &dyn Accel, env: &Environment, strategy: Strategy, seed: u64) -> Rendered {
    render_checked(scene, acc, env, settings(scene, EXTREME_SIZE, EXTREME_SPP, strategy, SamplerKind::Random, seed))
}

#[test]
fn case5_degenerate_triangles() {
    // A diffuse plane under a furnace, with zero-area triangles floating between it and the camera:
    // all three corners equal, collinear corners, and a zero-length edge. They must never be hit
    // (or, if hit, must not produce NaN); the plane then reads exactly ρ·L everywhere.
    let mut positions = Vec::new();
    let mut indices = Vec::new();
    for i in 0..16 {
        let t = i as f32 / 16.0;
        let (x, z) = (-0.6 + 1.2 * t, 0.5 - t);
        let base = positions.len() as u32;
        positions.extend([[x, 0.5, z], [x, 0.5, z], [x, 0.5, z]]);
        positions.extend([[x, 0.8, -z], [x + 0.3, 0.8, -z + 0.1], [x + 0.15, 0.8, -z + 0.05]]);
        positions.extend([[-x, 1.0, z], [-x, 1.0, z], [-x + 0.2, 1.1, z]]);
        indices.extend((0..9).map(|k| base + k));
    }
    let normals: Vec<[f32; 3]> = positions.iter().map(|_| [0.0, 1.0, 0.0]).collect();
    let rho = 0.5;
    let degenerate = MeshData { positions, normals: Some(normals), indices, material: 0, ..Default::default() };
    let (_dir, mut scene) = load(&SceneSpec {
        meshes: vec![ground(Vec3::ZERO, 1.5, 0), degenerate.clone()],
        materials: vec![MaterialData::phong("diffuse", [rho; 3], [0.0; 3], 0.0)],
        camera: Some((Vec3::new(0.0, 2.0, 0.0), Vec3::ZERO, 40.0)),
        environment: None,
    });
    // The loader drops the zero-area ones (the collinear corners round to a tiny non-zero area);
    // the backends must cope with all of them, so they go back in by hand.
    let kept = scene.triangle_count();
    assert_eq!(scene.warnings, [format!("dropped {} zero-area triangle(s), which can never be hit", 2 + 48 - kept)]);
    let as_vec3 = |v: &[[f32; 3]]| v.iter().map(|p| Vec3::from(*p)).collect::<Vec<_>>();
    let tris = degenerate.indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let normals = degenerate.normals.as_deref().map(as_vec3);
    scene.meshes.push(embrace::scene::Mesh::new(as_vec3(&degenerate.positions), tris, normals, 0));
    assert_eq!(scene.triangle_count(), kept + 48);
    let env = Environment::uniform(Rgb::ONE);
    for &backend in accel::COMPILED {
        let acc = accel::build(&scene, backend).expect("accel");
        for strategy in EVERY_STRATEGY {
            let out = extreme(&scene, acc.as_ref(), &env, strategy, 1);
            check_exact(
                &format!("degenerate {backend} {}", strategy.name()),
                &out,
                |_, _| Some(Rgb::splat(rho)),
                true,
                1e-5,
            );
        }
    }
}

#[test]
fn case5_grazing_rays() {
    // Camera 10⁻³ above a diffuse plane looking exactly horizontally with a 0.4° field of view:
    // the lower half of the image meets the plane at 0.0125°–0.2° from grazing.
    let rho = 0.5;
    let h = 1e-3;
    let (_dir, scene) = plane(
        MaterialData::phong("diffuse", [rho; 3], [0.0; 3], 0.0),
        20.0,
        Vec3::new(0.0, h, 0.0),
        Vec3::new(0.0, h, -1.0),
        0.4,
    );
    let env = Environment::uniform(Rgb::ONE);
    let half = EXTREME_SIZE / 2;
    for &backend in accel::COMPILED {
        let acc = accel::build(&scene, backend).expect("accel");
        for strategy in EVERY_STRATEGY {
            let out = extreme(&scene, acc.as_ref(), &env, strategy, 2);
            let what = format!("grazing {backend} {}", strategy.name());
            // Rows above the horizon see the furnace (exactly 1); rows wholly below see the plane.
            check_exact(
                &what,
                &out,
                |_, y| (y != half).then_some(Rgb::splat(if y < half { 1.0 } else { rho })),
                true,
                1e-5,
            );
            // The row that the horizon bounds mixes the two: between ρ and 1 within the noise.
            for x in 0..EXTREME_SIZE {
                let k = (half * EXTREME_SIZE + x) as usize;
                let (v, s) = (out.film.pixels[k].x, out.film.variance[k].x.sqrt());
                assert!(
                    v >= rho - 6.0 * s - 1e-6 && v <= 1.0 + 6.0 * s + 1e-6,
                    "{what}: horizon pixel {x} = {v} ± {s}"
                );
            }
        }
    }
}

#[test]
fn case5_shading_normals_facing_away() {
    // Every vertex normal tilted τ = 80° from the plane's +Y about Z: seen from above, the part of
    // the image on the +X side sees the back of the shading hemisphere (ω_o·n_s < 0), which the
    // BRDF treats as black. Elsewhere the exact value is ρ·L·(1 + cos τ)/2, the cosine-weighted
    // fraction of the shading hemisphere above the true surface (the tilted-plane sky-view factor).
    let tau = 80f32.to_radians();
    let ns = Vec3::new(tau.sin(), tau.cos(), 0.0);
    let rho = 0.5f32;
    let mut mesh = ground(Vec3::ZERO, 1.5, 0);
    mesh.normals = Some(vec![ns.to_array(); 4]);
    let (_dir, scene) = load(&SceneSpec {
        meshes: vec![mesh],
        materials: vec![MaterialData::phong("diffuse", [rho; 3], [0.0; 3], 0.0)],
        camera: Some((Vec3::new(0.0, 2.0, 0.0), Vec3::ZERO, 40.0)),
        environment: None,
    });
    let env = Environment::uniform(Rgb::ONE);
    let acc = accel::build(&scene, Backend::default()).expect("accel");
    let cam = scene.camera(None, 1.0).expect("camera");
    let lit = rho * (1.0 + tau.cos()) / 2.0;
    let expected = |x, y| {
        let facing = corners(&cam, EXTREME_SIZE, x, y).map(|d| (-d).dot(ns) > 0.0);
        if facing.iter().all(|&f| f) {
            Some(Rgb::splat(lit))
        } else if facing.iter().all(|&f| !f) {
            Some(Rgb::ZERO)
        } else {
            None
        }
    };
    let away = (0..EXTREME_SIZE * EXTREME_SIZE)
        .filter(|k| expected(k % EXTREME_SIZE, k / EXTREME_SIZE) == Some(Rgb::ZERO))
        .count();
    assert!(away > 100, "only {away} pixels face away");
    // 256 spp, not the suite's 64: the light sample's value here is 0 for most directions and
    // up to 4ρ for the rest, so at 64 spp the per-pixel variance estimate is too skewed for a 6σ
    // test (a pixel beyond it by chance: 3·10⁻⁴, simulated; about one render in six fails with
    // ~600 pixels); at 256 spp it is 2.5·10⁻⁶ a pixel.
    for strategy in EVERY_STRATEGY {
        let s = settings(&scene, EXTREME_SIZE, 4 * EXTREME_SPP, strategy, SamplerKind::Random, 3);
        let out = render_checked(&scene, acc.as_ref(), &env, s);
        check_exact(&format!("normals away {}", strategy.name()), &out, expected, true, 1e-5);
    }
}

#[test]
fn case5_all_black_map() {
    // A glossy sphere on a diffuse ground under a map of zeros: env and mis fall back to BRDF
    // sampling (the map has no distribution) and every pixel is exactly 0.
    let env = Environment::from_texels(16, 8, vec![Rgb::ZERO; 128], Mapping::LatLong, 1.0, 0.0).expect("map");
    assert!(!env.has_distribution());
    let (_dir, scene) = load(&SceneSpec {
        meshes: vec![uv_sphere(Vec3::new(0.0, 0.5, 0.0), 0.5, 16, 32, true, 0), ground(Vec3::ZERO, 2.0, 1)],
        materials: vec![
            MaterialData::phong("glossy", [0.3; 3], [0.5; 3], 50.0),
            MaterialData::phong("ground", [0.6; 3], [0.0; 3], 0.0),
        ],
        camera: Some((Vec3::new(0.0, 1.0, 2.5), Vec3::new(0.0, 0.35, 0.0), 40.0)),
        environment: None,
    });
    let acc = accel::build(&scene, Backend::default()).expect("accel");
    for strategy in EVERY_STRATEGY {
        let out = extreme(&scene, acc.as_ref(), &env, strategy, 4);
        assert_eq!(out.fell_back, strategy != Strategy::Bsdf);
        assert!(
            out.film.pixels.iter().chain(&out.film.variance).all(|&p| p == Rgb::ZERO),
            "{}: not black",
            strategy.name()
        );
    }
}

#[test]
fn case5_one_texel_map_is_a_furnace() {
    // A 1×1 lat-long map is a uniform environment: a flat-shaded (convex) diffuse sphere under it
    // reads exactly ρ·L inside its silhouette and L outside.
    let l = Rgb::new(0.7, 0.8, 0.9);
    let env = Environment::from_texels(1, 1, vec![l], Mapping::LatLong, 1.0, 0.0).expect("map");
    let rho = 0.6;
    let (_dir, scene) = load(&SceneSpec {
        meshes: vec![uv_sphere(Vec3::ZERO, 1.0, 24, 48, false, 0)],
        materials: vec![MaterialData::phong("diffuse", [rho; 3], [0.0; 3], 0.0)],
        ..Default::default()
    });
    let acc = accel::build(&scene, Backend::default()).expect("accel");
    let cam = scene.camera(None, 1.0).expect("camera");
    let hits = |x, y| {
        corners(&cam, EXTREME_SIZE, x, y).map(|d| acc.intersect(&embrace::accel::Ray::new(cam.position, d)).is_some())
    };
    for strategy in EVERY_STRATEGY {
        let out = extreme(&scene, acc.as_ref(), &env, strategy, 5);
        let what = format!("one texel {}", strategy.name());
        check_exact(
            &what,
            &out,
            |x, y| {
                let h = hits(x, y);
                if h.iter().all(|&b| b) {
                    Some(l * rho)
                } else {
                    None
                }
            },
            true,
            1e-5,
        );
        // Silhouette pixels mix the two values: each channel between ρL and L within the noise.
        for (k, (p, v)) in out.film.pixels.iter().zip(&out.film.variance).enumerate() {
            for c in 0..3 {
                let s = 6.0 * v[c].sqrt() + 1e-5;
                assert!(p[c] >= rho * l[c] - s && p[c] <= l[c] + s, "{what}: pixel {k} channel {c} = {}", p[c]);
            }
        }
    }
}

#[test]
fn case5_dynamic_range_1e8() {
    // Sky texels 10⁻⁴ and one texel of 10⁴ (a dynamic range of 10⁸). (a) The bright texel above a
    // diffuse plane: env and mis match the analytic irradiance. (b) The bright texel below the
    // plane's horizon: the plane sees only the dim sky, which env sampling reaches with probability
    // ~10⁻⁵ per sample; the dim texels must keep a positive pdf, and mis must stay exact.
    let (w, h) = (64, 32);
    let rho = 0.8f32;
    let (_dir, scene) = plane_from_above(MaterialData::phong("diffuse", [rho; 3], [0.0; 3], 0.0));
    let acc = accel::build(&scene, Backend::default()).expect("accel");
    for (name, row) in [("above", 10usize), ("below", 22usize)] {
        let mut texels = vec![Rgb::splat(1e-4); w * h];
        texels[row * w + 20] = Rgb::splat(1e4);
        let env = Environment::from_texels(w, h, texels.clone(), Mapping::LatLong, 1.0, 0.0).expect("map");
        assert!(env.pdf(Vec3::new(0.3, 0.9, 0.2).normalize()) > 0.0, "a dim texel lost its pdf");
        let e = (rho as f64 / PI * plane_irradiance(w, h, &texels)) as f32;
        for strategy in EVERY_STRATEGY {
            let out = extreme(&scene, acc.as_ref(), &env, strategy, 6);
            let what = format!("range 1e8 {name} {}", strategy.name());
            // bsdf cannot resolve the single bright texel (a = above), env cannot find the sky (b).
            let checked = !matches!((name, strategy), ("above", Strategy::Bsdf) | ("below", Strategy::Env));
            if checked {
                check_exact(&what, &out, |_, _| Some(Rgb::splat(e)), true, 1e-5);
            } else {
                let reference = vec![e as f64; out.film.pixels.len()];
                eprintln!(
                    "{what}: relMSE {:.3e} (not bounded: the failing method)",
                    rel_mse(&out.film.pixels, &reference)
                );
            }
        }
    }
}

/// A Phong plane seen from above under a uniform environment L = 1, with the lobe wholly above the
/// horizon: the specular albedo for a view ω_o is exactly ρs·cos θ_o (the (n+2)/(2π) normalisation
/// times the lobe's mean cosine), so a pixel's exact value is ρd + ρs·avg(ω_o·Y).
/// `strategies`: (strategy, per-pixel check); a strategy not listed only has to stay finite.
fn check_phong_furnace(name: &str, rd: f32, rs: f32, n: f32, strategies: &[(Strategy, bool)]) {
    let (_dir, scene) = plane_from_above(MaterialData::phong(name, [rd; 3], [rs; 3], n));
    assert!(scene.warnings.is_empty(), "{name}: {:?}", scene.warnings);
    let p = scene.materials[0].phong_at(None);
    assert_eq!((p.rho_d().x, p.rho_s().x, p.exponent()), (rd, rs, n), "{name}: the material was changed");
    let env = Environment::uniform(Rgb::ONE);
    let acc = accel::build(&scene, Backend::default()).expect("accel");
    let cam = scene.camera(None, 1.0).expect("camera");
    let expected: Vec<f32> = (0..EXTREME_SIZE * EXTREME_SIZE)
        .map(|k| {
            let cos_o = pixel_average(&cam, EXTREME_SIZE, k % EXTREME_SIZE, k / EXTREME_SIZE, |d| -d.y as f64);
            (rd as f64 + rs as f64 * cos_o) as f32
        })
        .collect();
    for strategy in EVERY_STRATEGY {
        let out = extreme(&scene, acc.as_ref(), &env, strategy, 7);
        let what = format!("{name} {}", strategy.name());
        match strategies.iter().find(|s| s.0 == strategy) {
            Some(&(_, per_pixel)) => {
                let e = |x, y| Some(Rgb::splat(expected[(y * EXTREME_SIZE + x) as usize]));
                check_exact(&what, &out, e, per_pixel, 1e-5);
            }
            None => eprintln!("{what}: finite (its estimate is not bounded: the failing method)"),
        }
    }
}

#[test]
fn case5_phong_exponent_1e6() {
    // Env sampling cannot find a lobe of width ~n^(-1/2) = 10⁻³ rad; it only has to stay finite.
    check_phong_furnace(
        "n=1e6",
        0.0,
        1.0,
        1e6,
        &[(Strategy::Bsdf, true), (Strategy::Mis, true), (Strategy::Product, true)],
    );
}

#[test]
fn case5_exactly_conserving_material() {
    // ρd + ρs = 0.25 + 0.75 = 1 exactly in f32: no warning, no rescaling, and the furnace value
    // ρd + ρs·cos θ_o ≤ 1 is met by every strategy.
    // Env sampling meets the n = 50 lobe in ~1 % of its samples, too rarely at 64 spp for a
    // per-pixel variance estimate: it is checked on the pooled mean only.
    check_phong_furnace(
        "rd+rs=1",
        0.25,
        0.75,
        50.0,
        &[(Strategy::Bsdf, true), (Strategy::Env, false), (Strategy::Mis, true), (Strategy::Product, true)],
    );
}
