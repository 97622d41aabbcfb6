//! Importance sampling of the real HDRIs (skipped when `../shared/assets/hdri/` is absent): a
//! chi-square test of `sample` against `pdf` with the shared harness, and (ignored) a timing.

use embrace::env::{Environment, Mapping};
use embrace::sampling::chi2::{self, ChiSquareConfig};
use glam::Vec2;
use std::path::{Path, PathBuf};

fn asset(name: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/hdri").join(name);
    let p = if p.is_file() { p } else { Path::new("/work/shared/assets/hdri").join(name) };
    if p.is_file() {
        Some(p)
    } else {
        eprintln!("skipping: {name} not found under shared/assets/hdri");
        None
    }
}

/// A sequence of points in [0,1)² (a 64-bit LCG; the top 24 bits of each half).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> Vec2 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let a = (self.0 >> 40) as f32 / 16_777_216.0;
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let b = (self.0 >> 40) as f32 / 16_777_216.0;
        Vec2::new(a, b)
    }
}

/// Chi-square over `nx × ny` uv blocks aligned with the texels; a block's expected mass is
/// Σ over its texels of pdf·|dω/duv|·(texel area), the pdf read at each texel's centre.
fn block_chi2(e: &Environment, (nx, ny): (usize, usize), samples: usize) -> chi2::ChiSquareResult {
    let (w, h) = (e.width(), e.height());
    let m = e.mapping();
    let cfg = ChiSquareConfig { samples, seed: 17, num_tests: 2, ..Default::default() };
    let mut counts = vec![0.0; nx * ny];
    let mut unbinned = 0;
    let mut rng = Lcg(cfg.seed);
    for _ in 0..samples {
        match e.sample(rng.next()) {
            None => unbinned += 1,
            Some(s) => {
                let uv = m.dir_to_uv(s.dir);
                let i = ((uv.x * nx as f32) as usize).min(nx - 1);
                let j = ((uv.y * ny as f32) as usize).min(ny - 1);
                counts[j * nx + i] += 1.0;
            }
        }
    }
    let mut expected = vec![0.0; nx * ny];
    for y in 0..h {
        for x in 0..w {
            let uv = Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
            if let Some(d) = m.uv_to_dir(uv) {
                let mass = e.pdf(d) as f64 * m.jacobian(uv) as f64 / (w * h) as f64;
                expected[(y * ny / h) * nx + x * nx / w] += mass;
            }
        }
    }
    chi2::test_counts(&counts, &expected, unbinned, None, &cfg)
}

/// SPEC's lat-long (u, v) of a direction, in f64 (written out again here, independently of the
/// crate, so that binning does not round a sample across a texel edge).
fn latlong_uv(d: glam::Vec3) -> (f64, f64) {
    let (x, y, z) = (d.x as f64, d.y as f64, d.z as f64);
    let u = x.atan2(-z) / (2.0 * std::f64::consts::PI);
    let u = if u < 0.0 { u + 1.0 } else { u };
    (u.min(1.0 - 1e-15), x.hypot(z).atan2(y) / std::f64::consts::PI)
}

/// Chi-square zoomed onto the texel window [x0, x1) × [y0, y1) of a lat-long map, each texel
/// split into k × k bins; samples outside the window are unbinned. A bin's expected mass is
/// ∫ pdf |dω/duv| duv by a 4×4 midpoint rule.
fn zoom_chi2(
    e: &Environment,
    (x0, x1, y0, y1): (usize, usize, usize, usize),
    k: usize,
    samples: usize,
) -> chi2::ChiSquareResult {
    let (w, h) = (e.width() as f64, e.height() as f64);
    let (nx, ny) = ((x1 - x0) * k, (y1 - y0) * k);
    let cfg = ChiSquareConfig { samples, seed: 23, num_tests: 3, ..Default::default() };
    let mut counts = vec![0.0; nx * ny];
    let mut unbinned = 0;
    let mut rng = Lcg(cfg.seed);
    for _ in 0..samples {
        let Some(s) = e.sample(rng.next()) else {
            unbinned += 1;
            continue;
        };
        let (u, v) = latlong_uv(s.dir);
        let (fx, fy) = ((u * w - x0 as f64) * k as f64, (v * h - y0 as f64) * k as f64);
        if fx < 0.0 || fy < 0.0 || fx >= nx as f64 || fy >= ny as f64 {
            unbinned += 1;
            continue;
        }
        counts[fy as usize * nx + fx as usize] += 1.0;
    }
    let q = 4;
    let mut expected = vec![0.0; nx * ny];
    for j in 0..ny {
        for i in 0..nx {
            let mut sum = 0.0;
            for b in 0..q {
                for a in 0..q {
                    let u = (x0 as f64 + (i as f64 + (a as f64 + 0.5) / q as f64) / k as f64) / w;
                    let v = (y0 as f64 + (j as f64 + (b as f64 + 0.5) / q as f64) / k as f64) / h;
                    let uv = Vec2::new(u as f32, v as f32);
                    if let Some(d) = Mapping::LatLong.uv_to_dir(uv) {
                        sum += e.pdf(d) as f64 * Mapping::LatLong.jacobian(uv) as f64;
                    }
                }
            }
            expected[j * nx + i] = sum / (q * q) as f64 / (w * h * (k * k) as f64);
        }
    }
    chi2::test_counts(&counts, &expected, unbinned, None, &cfg)
}

#[test]
fn chi2_real_hdris() {
    for name in ["quarry_01_1k.hdr", "tests/spot1Lux.hdr"] {
        let Some(path) = asset(name) else { continue };
        let (e, _) = Environment::load(&path, Mapping::LatLong, 1.0, 0.0, false).unwrap_or_else(|err| panic!("{err}"));
        if name.contains("spot") {
            // All of spot1Lux's light is one texel, (597, 213): zoom onto it and its neighbours.
            let r = zoom_chi2(&e, (596, 599, 212, 215), 8, 200_000);
            assert!(r.passed, "{name}: {r}");
            assert!((r.pdf_integral - 1.0).abs() < 1e-4, "{name}: {r}");
            eprintln!("{name} zoomed: {r}");
        } else {
            let r = block_chi2(&e, (256, 128), 400_000);
            assert!(r.passed, "{name}: {r}");
            assert!((r.pdf_integral - 1.0).abs() < 1e-4, "{name}: {r}");
            eprintln!("{name}: {r}");
            // The sun's neighbourhood: 16×16 texels about the brightest one, 2×2 bins each.
            let (w, h) = (e.width(), e.height());
            let (mut best, mut at) = (0.0, (0, 0));
            for y in 0..h {
                for x in 0..w {
                    let uv = Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
                    let l = Mapping::LatLong.uv_to_dir(uv).map_or(0.0, |d| embrace::luminance(e.radiance(d)));
                    if l > best {
                        (best, at) = (l, (x, y));
                    }
                }
            }
            let (x0, y0) = (at.0.clamp(8, w - 8) - 8, at.1.clamp(8, h - 8) - 8);
            let r = zoom_chi2(&e, (x0, x0 + 16, y0, y0 + 16), 2, 400_000);
            assert!(r.passed, "{name} around the sun at {at:?}: {r}");
            eprintln!("{name} around the sun at {at:?} (Y = {best}): {r}");
        }
        // Every sample's weight is the map's luminance integral (lat-long within-texel sampling).
        let sigma = e.luminance_integral();
        let mut rng = Lcg(3);
        for _ in 0..100_000 {
            if let Some(s) = e.sample(rng.next()) {
                let wgt = embrace::luminance(s.radiance) as f64 / s.pdf as f64;
                assert!((wgt - sigma).abs() < 1e-4 * sigma, "{name}: {wgt} vs {sigma}");
                assert_eq!(e.pdf(s.dir), s.pdf);
            }
        }
    }
}

#[test]
fn chi2_real_probe() {
    let Some(path) = asset("probes/rnl_probe.hdr") else {
        return;
    };
    let (e, _) = Environment::load(&path, Mapping::Angular, 1.0, 0.0, false).unwrap_or_else(|err| panic!("{err}"));
    // 4×4-texel blocks; the rim's clipped texels are read at their centres only, which misses
    // a sliver of mass where J → 0, hence the looser normalisation check.
    let r = block_chi2(&e, (225, 225), 400_000);
    assert!(r.passed, "rnl_probe: {r}");
    assert!((r.pdf_integral - 1.0).abs() < 1e-3, "rnl_probe: {r}");
    eprintln!("rnl_probe (angular): {r}");
}

/// CPU seconds this thread has used (utime + stime from /proc, 10 ms ticks), or `None` off Linux:
/// on a shared machine wall-clock time mostly measures the other jobs.
fn thread_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Runs `f` n times; (wall ns, CPU ns) per call.
fn time_per_call(n: usize, mut f: impl FnMut()) -> (f64, Option<f64>) {
    let cpu0 = thread_cpu_seconds();
    let t = std::time::Instant::now();
    for _ in 0..n {
        f();
    }
    let wall = t.elapsed().as_nanos() as f64 / n as f64;
    let cpu = match (cpu0, thread_cpu_seconds()) {
        (Some(a), Some(b)) => Some((b - a) * 1e9 / n as f64),
        _ => None,
    };
    (wall, cpu)
}

/// `cargo test --test env_sampling time_ -- --ignored --nocapture` prints ns per sample
/// (wall and thread CPU time; add `CARGO_PROFILE_DEV_OPT_LEVEL=3` for optimised code).
#[test]
#[ignore]
fn time_sampling_quarry() {
    let Some(path) = asset("quarry_01_1k.hdr") else {
        return;
    };
    let t0 = std::time::Instant::now();
    let (e, _) = Environment::load(&path, Mapping::LatLong, 1.0, 0.0, false).unwrap_or_else(|err| panic!("{err}"));
    let load = t0.elapsed();
    let n = 4_000_000;
    let mut acc = 0.0f32;
    let mut rng = Lcg(1);
    let (ws, cs) = time_per_call(n, || {
        if let Some(s) = e.sample(rng.next()) {
            acc += s.pdf;
        }
    });
    let mut rng = Lcg(2);
    let (wp, cp) = time_per_call(n, || {
        let d = Mapping::LatLong.uv_to_dir(rng.next()).unwrap_or(glam::Vec3::Y);
        acc += e.pdf(d);
    });
    let mut rng = Lcg(2);
    let (wu, cu) = time_per_call(n, || {
        acc += Mapping::LatLong.uv_to_dir(rng.next()).unwrap_or(glam::Vec3::Y).x;
    });
    eprintln!(
        "quarry 1024×512: load+build {:.1} ms; ns per call wall/CPU: sample {ws:.0}/{:.0}, \
         uv_to_dir+pdf {wp:.0}/{:.0}, uv_to_dir alone {wu:.0}/{:.0} [{acc:e}]",
        load.as_secs_f64() * 1e3,
        cs.unwrap_or(f64::NAN),
        cp.unwrap_or(f64::NAN),
        cu.unwrap_or(f64::NAN),
    );
}
