//! Monte Carlo estimators of ∫₀¹ f on test integrands: plain, importance sampled, with a
//! control variate (unit or optimal coefficient) and stratified, each with its standard error.

use rand_core::RngCore;

/// An estimate of an integral with its standard error sqrt(Var(F)/n).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// The estimated integral.
    pub value: f64,
    /// Estimated standard deviation of `value`.
    pub std_error: f64,
    /// Number of integrand evaluations.
    pub n: usize,
}

impl Estimate {
    /// Mean and standard error sqrt(s²/n) of i.i.d. samples (s² the unbiased sample variance).
    pub fn from_samples(samples: impl IntoIterator<Item = f64>) -> Estimate {
        let mut s = RunningStats::default();
        for x in samples {
            s.push(x);
        }
        s.estimate()
    }

    /// Variance of one sample, n·std_error².
    pub fn sample_variance(&self) -> f64 {
        self.std_error * self.std_error * self.n as f64
    }
}

/// Welford's running mean and variance: mean, M2 = Σ (x − mean)².
#[derive(Clone, Copy, Debug, Default)]
pub struct RunningStats {
    n: usize,
    mean: f64,
    m2: f64,
}

impl RunningStats {
    /// Add one value: δ = x − mean, mean += δ/n, M2 += δ (x − mean).
    pub fn push(&mut self, x: f64) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }

    /// Count of values.
    pub fn count(&self) -> usize {
        self.n
    }

    /// Their mean.
    pub fn mean(&self) -> f64 {
        self.mean
    }

    /// Unbiased variance M2/(n − 1) (0 for n < 2).
    pub fn variance(&self) -> f64 {
        if self.n < 2 {
            0.0
        } else {
            self.m2 / (self.n - 1) as f64
        }
    }

    /// The mean as an [`Estimate`] with standard error sqrt(variance/n).
    pub fn estimate(&self) -> Estimate {
        Estimate { value: self.mean, std_error: (self.variance() / self.n.max(1) as f64).sqrt(), n: self.n }
    }
}

/// Uniform f64 in [0,1) from 53 random bits.
#[inline]
pub fn uniform_f64(rng: &mut impl RngCore) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
}

/// Plain MC: (1/n) Σ f(Uᵢ), Uᵢ uniform on [0,1).
pub fn plain_mc(f: impl Fn(f64) -> f64, n: usize, rng: &mut impl RngCore) -> Estimate {
    Estimate::from_samples((0..n).map(|_| f(uniform_f64(rng))))
}

/// Importance sampling: (1/n) Σ f(Xᵢ)/p(Xᵢ) with (Xᵢ, p(Xᵢ)) = sample(Uᵢ); samples with
/// p = 0 contribute 0.
pub fn importance_sampled(
    f: impl Fn(f64) -> f64,
    sample: impl Fn(f64) -> (f64, f64),
    n: usize,
    rng: &mut impl RngCore,
) -> Estimate {
    Estimate::from_samples((0..n).map(|_| {
        let (x, p) = sample(uniform_f64(rng));
        if p > 0.0 {
            f(x) / p
        } else {
            0.0
        }
    }))
}

/// Control variate with coefficient 1: G + (1/n) Σ (f(Uᵢ) − g(Uᵢ)), G = ∫₀¹ g known.
pub fn control_variate(
    f: impl Fn(f64) -> f64,
    g: impl Fn(f64) -> f64,
    g_integral: f64,
    n: usize,
    rng: &mut impl RngCore,
) -> Estimate {
    let mut e = Estimate::from_samples((0..n).map(|_| {
        let u = uniform_f64(rng);
        f(u) - g(u)
    }));
    e.value += g_integral;
    e
}

/// Control variate with the optimal coefficient β = Cov(f, g)/Var(g) estimated from the same
/// samples: mean(f) − β (mean(g) − G); its variance is Var(f)(1 − ρ²). Returns (estimate, β).
pub fn control_variate_optimal(
    f: impl Fn(f64) -> f64,
    g: impl Fn(f64) -> f64,
    g_integral: f64,
    n: usize,
    rng: &mut impl RngCore,
) -> (Estimate, f64) {
    let pairs = paired_samples(&f, &g, n, rng);
    let (cov, _, var_g) = co_moments(&pairs);
    let beta = if var_g > 0.0 { cov / var_g } else { 0.0 };
    let mut e = Estimate::from_samples(pairs.iter().map(|&(a, b)| a - beta * (b - g_integral)));
    // One degree of freedom went into β.
    if n > 2 {
        e.std_error *= ((n - 1) as f64 / (n - 2) as f64).sqrt();
    }
    (e, beta)
}

/// Stratified: `strata` equal intervals of [0,1), `per_stratum` uniform samples in each;
/// value Σₖ (1/K) meanₖ, variance Σₖ sₖ²/(K² m).
pub fn stratified(f: impl Fn(f64) -> f64, strata: usize, per_stratum: usize, rng: &mut impl RngCore) -> Estimate {
    let k = strata.max(1);
    let m = per_stratum.max(1);
    let (mut value, mut var) = (0.0, 0.0);
    for s in 0..k {
        let mut st = RunningStats::default();
        for _ in 0..m {
            st.push(f((s as f64 + uniform_f64(rng)) / k as f64));
        }
        value += st.mean() / k as f64;
        var += st.variance() / (m as f64 * (k * k) as f64);
    }
    Estimate { value, std_error: var.sqrt(), n: k * m }
}

/// Sample correlation ρ of f and g at n common uniform points.
pub fn correlation(f: impl Fn(f64) -> f64, g: impl Fn(f64) -> f64, n: usize, rng: &mut impl RngCore) -> f64 {
    let (c, vf, vg) = co_moments(&paired_samples(&f, &g, n, rng));
    if vf > 0.0 && vg > 0.0 {
        c / (vf * vg).sqrt()
    } else {
        0.0
    }
}

/// (f(u), g(u)) at n common uniform points.
fn paired_samples(
    f: &impl Fn(f64) -> f64,
    g: &impl Fn(f64) -> f64,
    n: usize,
    rng: &mut impl RngCore,
) -> Vec<(f64, f64)> {
    (0..n)
        .map(|_| {
            let u = uniform_f64(rng);
            (f(u), g(u))
        })
        .collect()
}

/// Unnormalised (Σ(f−f̄)(g−ḡ), Σ(f−f̄)², Σ(g−ḡ)²) of paired samples.
fn co_moments(pairs: &[(f64, f64)]) -> (f64, f64, f64) {
    let nf = pairs.len().max(1) as f64;
    let mf = pairs.iter().map(|p| p.0).sum::<f64>() / nf;
    let mg = pairs.iter().map(|p| p.1).sum::<f64>() / nf;
    pairs.iter().fold((0.0, 0.0, 0.0), |(c, vf, vg), &(a, b)| {
        (c + (a - mf) * (b - mg), vf + (a - mf) * (a - mf), vg + (b - mg) * (b - mg))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_pcg::Pcg32;

    #[test]
    fn estimators_are_unbiased_on_polynomials() {
        let mut rng = Pcg32::new(1, 2);
        let f = |x: f64| 3.0 * x * x; // ∫ = 1
        let checks = [
            plain_mc(f, 20_000, &mut rng),
            importance_sampled(f, |u| (u.sqrt(), 2.0 * u.sqrt()), 20_000, &mut rng),
            control_variate(f, |x| 3.0 * x - 0.5, 1.0, 20_000, &mut rng),
            control_variate_optimal(f, |x| x, 0.5, 20_000, &mut rng).0,
            stratified(f, 100, 4, &mut rng),
        ];
        for e in checks {
            assert!((e.value - 1.0).abs() < 5.0 * e.std_error, "{e:?}");
            assert!(e.std_error > 0.0 && e.std_error < 0.02, "{e:?}");
        }
        // Importance sampling with p ∝ f has zero variance.
        let e = importance_sampled(f, |u| (u.cbrt(), 3.0 * u.cbrt().powi(2)), 1000, &mut rng);
        assert!(e.std_error < 1e-9 && (e.value - 1.0).abs() < 1e-9, "{e:?}");
    }
}
