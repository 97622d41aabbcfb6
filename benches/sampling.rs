//! Nanoseconds per sample of the lecture's sampling methods, side by side:
//! - `sample/…`: CDF bisection (the renderer's) against the alias table, n = 16, 1024, 2²⁰;
//! - `sample_2d/…`: the two 2D options on a 1024×512 table, marginal then conditional (the
//!   renderer's) against one flattened CDF;
//! - `cos_power/…`: t = cos α of a cos^n Phong lobe, p(t) = (n+1) tⁿ, by the transformation
//!   method (the renderer's inverse CDF, on reused uniforms), plain rejection and the Ziggurat
//!   method (both drawing from PCG32), n = 1, 10, 100; their acceptance rates are printed first.
//!
//! Run: `cargo bench --bench sampling -- --measurement-time 2 --warm-up-time 1`.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use embrace::sampling::study::{rejection_sample, AliasTable, FlatDistribution2D, OneMinusPower, Ziggurat};
use embrace::sampling::{Distribution1D, Distribution2D};
use glam::Vec2;
use rand_pcg::Pcg32;

/// Skewed weights (a hash in [0, 1) cubed), so that bisection paths and alias thresholds vary.
fn weights(n: usize) -> Vec<f32> {
    (0..n)
        .map(|i| {
            let h = (i as u32).wrapping_mul(0x9e37_79b9).rotate_left(13).wrapping_mul(0x85eb_ca6b);
            let x = (h >> 8) as f32 / 16_777_216.0;
            x * x * x + 1e-3
        })
        .collect()
}

/// 4096 pseudo-random uniforms, reused, so that the timing is the table lookup, not the RNG.
fn uniforms() -> Vec<f32> {
    (0..4096u32).map(|i| (i.wrapping_mul(0x2c1b_3c6d).wrapping_add(0x297a_2d39) >> 8) as f32 / 16_777_216.0).collect()
}

fn discrete(c: &mut Criterion) {
    let us = uniforms();
    let mut g = c.benchmark_group("sample");
    g.throughput(Throughput::Elements(us.len() as u64));
    for n in [16usize, 1024, 1 << 20] {
        let w = weights(n);
        let cdf = Distribution1D::new(&w).unwrap();
        let alias = AliasTable::new(&w).unwrap();
        g.bench_with_input(BenchmarkId::new("cdf_bisection", n), &n, |b, _| {
            b.iter(|| us.iter().fold(0usize, |acc, &u| acc ^ cdf.sample(black_box(u)).0))
        });
        g.bench_with_input(BenchmarkId::new("alias", n), &n, |b, _| {
            b.iter(|| us.iter().fold(0usize, |acc, &u| acc ^ alias.sample(black_box(u)).0))
        });
    }
    g.finish();
}

fn two_d(c: &mut Criterion) {
    let us = uniforms();
    let pairs: Vec<Vec2> = us.iter().zip(us.iter().rev()).map(|(&a, &b)| Vec2::new(a, b)).collect();
    let (w, h) = (1024, 512);
    let table = weights(w * h);
    let mc = Distribution2D::new(&table, w, h).unwrap();
    let flat = FlatDistribution2D::new(&table, w, h).unwrap();
    let mut g = c.benchmark_group("sample_2d");
    g.throughput(Throughput::Elements(pairs.len() as u64));
    g.bench_function("marginal_conditional", |b| {
        b.iter(|| pairs.iter().fold(0usize, |acc, &u| acc ^ mc.sample_discrete(black_box(u)).0 .0))
    });
    g.bench_function("flat", |b| {
        b.iter(|| pairs.iter().fold(0usize, |acc, &u| acc ^ flat.sample_discrete(black_box(u)).0 .0))
    });
    g.finish();
}

const EXPONENTS: [f32; 3] = [1.0, 10.0, 100.0];
const LAYERS: usize = 128;
const BATCH: usize = 4096;

/// Proposals per accepted sample of plain rejection and of the ziggurat, over 10⁵ samples each.
fn print_acceptance() {
    println!("cos_power acceptance (accepted / proposed over 1e5 samples; the ziggurat has {LAYERS} layers):");
    for n in EXPONENTS {
        let pdf = move |t: f32| (n + 1.0) * t.powf(n);
        let mut rng = Pcg32::new(1, 2);
        let tries: u64 =
            (0..100_000).map(|_| rejection_sample(pdf, 0.0, 1.0, n + 1.0, &mut rng).unwrap().1 as u64).sum();
        let z = Ziggurat::new(OneMinusPower::new(n as f64).unwrap(), LAYERS).unwrap();
        let ztries: u64 = (0..100_000).map(|_| z.sample(&mut rng).1 as u64).sum();
        println!(
            "  n = {n:>5}: rejection {:.4} (1/(n+1) = {:.4}), ziggurat {:.4}",
            1e5 / tries as f64,
            1.0 / (n as f64 + 1.0),
            1e5 / ztries as f64
        );
    }
}

fn cos_power(c: &mut Criterion) {
    print_acceptance();
    let us = uniforms();
    let mut g = c.benchmark_group("cos_power");
    g.throughput(Throughput::Elements(BATCH as u64));
    for n in EXPONENTS {
        let e = 1.0 / (n as f64 + 1.0);
        let pdf = move |t: f32| (n + 1.0) * t.powf(n);
        let z = Ziggurat::new(OneMinusPower::new(n as f64).unwrap(), LAYERS).unwrap();
        // The inverse CDF alone, t = u^(1/(n+1)), as the renderer's lobe warp computes it (in f64).
        g.bench_with_input(BenchmarkId::new("inverse", n), &n, |b, _| {
            b.iter(|| us.iter().fold(0f64, |acc, &u| acc + (black_box(u) as f64).powf(e)))
        });
        let mut rng = Pcg32::new(3, 4);
        g.bench_with_input(BenchmarkId::new("rejection", n), &n, |b, _| {
            b.iter(|| {
                (0..BATCH).fold(0f32, |acc, _| acc + rejection_sample(pdf, 0.0, 1.0, n + 1.0, &mut rng).unwrap().0)
            })
        });
        let mut rng = Pcg32::new(5, 6);
        g.bench_with_input(BenchmarkId::new("ziggurat", n), &n, |b, _| {
            b.iter(|| (0..BATCH).fold(0f64, |acc, _| acc + (1.0 - z.sample(&mut rng).0)))
        });
    }
    g.finish();
}

/// An environment map's light samples, 1024×512 texels of skewed luminance: one at a time
/// (`sample_from`) against a batch of 1024 at once (`sample_many`, the integrator's), for both
/// distributions (luminance; compensated, max(0, Y − Ȳ)).
fn env_samples(c: &mut Criterion) {
    use embrace::env::{Environment, Importance, Mapping};
    let us = uniforms();
    let pairs: Vec<Vec2> = us.iter().zip(us.iter().rev()).map(|(&a, &b)| Vec2::new(a, b)).collect();
    let (w, h) = (1024, 512);
    let texels = weights(w * h).into_iter().map(|y| glam::Vec3::splat(y * 10.0)).collect();
    let env = Environment::from_texels(w, h, texels, Mapping::LatLong, 1.0, 0.0).unwrap();
    let mut g = c.benchmark_group("env_sample");
    g.throughput(Throughput::Elements(pairs.len() as u64));
    for (name, imp) in [("luminance", Importance::Luminance), ("compensated", Importance::Compensated)] {
        g.bench_function(BenchmarkId::new("one_at_a_time", name), |b| {
            b.iter(|| pairs.iter().filter(|&&u| env.sample_from(imp, black_box(u)).is_some()).count())
        });
        let (mut draws, mut out) = (embrace::env::Draws::default(), Vec::new());
        g.bench_function(BenchmarkId::new("batch_1024", name), |b| {
            b.iter(|| {
                pairs
                    .chunks(1024)
                    .map(|p| {
                        env.sample_many(imp, black_box(p), None, &mut draws, &mut out);
                        out.iter().filter(|s| s.is_some()).count()
                    })
                    .sum::<usize>()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, discrete, two_d, cos_power, env_samples);
criterion_main!(benches);
