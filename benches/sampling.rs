//! Nanoseconds per sample of CDF bisection against the alias table, n = 16, 1024, 2²⁰.
//! Run: `cargo bench --bench sampling -- --measurement-time 2 --warm-up-time 1`.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use embrace::sampling::{AliasTable, Distribution1D};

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

fn bench(c: &mut Criterion) {
    let us = uniforms();
    let mut g = c.benchmark_group("sample");
    g.throughput(Throughput::Elements(us.len() as u64));
    for n in [16usize, 1024, 1 << 20] {
        let w = weights(n);
        let cdf = Distribution1D::new(&w).unwrap();
        let alias = AliasTable::new(&w).unwrap();
        g.bench_with_input(BenchmarkId::new("cdf_bisection", n), &n, |b, _| {
            b.iter(|| {
                let mut acc = 0usize;
                for &u in &us {
                    acc ^= cdf.sample(black_box(u)).0;
                }
                acc
            })
        });
        g.bench_with_input(BenchmarkId::new("alias", n), &n, |b, _| {
            b.iter(|| {
                let mut acc = 0usize;
                for &u in &us {
                    acc ^= alias.sample(black_box(u)).0;
                }
                acc
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
