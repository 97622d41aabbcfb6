//! The χ² distribution's p-value through the regularised incomplete gamma functions (series
//! below a + 1, Legendre's continued fraction above), accurate in relative terms for tiny p.

use std::f64::consts::PI;

/// Survival function of the χ² distribution: P(χ²_k ≥ x) = Q(k/2, x/2).
pub fn chi2_p_value(x: f64, dof: f64) -> f64 {
    regularized_gamma_q(0.5 * dof, 0.5 * x)
}

/// ln Γ(a) for a > 0: Stirling's series after shifting a ≥ 15 by Γ(a+1) = aΓ(a) (|error| < 10⁻¹⁴).
pub fn ln_gamma(a: f64) -> f64 {
    let mut shift = 0.0;
    let mut x = a;
    while x < 15.0 {
        shift -= x.ln();
        x += 1.0;
    }
    let inv = 1.0 / x;
    let inv2 = inv * inv;
    let series =
        inv * (1.0 / 12.0 - inv2 * (1.0 / 360.0 - inv2 * (1.0 / 1260.0 - inv2 * (1.0 / 1680.0 - inv2 / 1188.0))));
    shift + (x - 0.5) * x.ln() - x + 0.5 * (2.0 * PI).ln() + series
}

/// Regularised lower incomplete gamma P(a, x) = γ(a, x)/Γ(a).
pub fn regularized_gamma_p(a: f64, x: f64) -> f64 {
    if a.is_nan() || a <= 0.0 || x.is_nan() {
        return f64::NAN;
    }
    if x <= 0.0 {
        return 0.0;
    }
    if x < a + 1.0 {
        gamma_series(a, x)
    } else {
        1.0 - gamma_cf(a, x)
    }
}

/// Regularised upper incomplete gamma Q(a, x) = Γ(a, x)/Γ(a) = 1 − P(a, x), accurate in relative
/// terms for tiny Q (continued fraction) and for a up to ~10⁷.
pub fn regularized_gamma_q(a: f64, x: f64) -> f64 {
    if a.is_nan() || a <= 0.0 || x.is_nan() {
        return f64::NAN;
    }
    if x <= 0.0 {
        return 1.0;
    }
    if x == f64::INFINITY {
        return 0.0;
    }
    if x < a + 1.0 {
        1.0 - gamma_series(a, x)
    } else {
        gamma_cf(a, x)
    }
}

/// ln of the prefactor xᵃ e⁻ˣ / Γ(a) shared by the series and the continued fraction.
fn gamma_prefactor_ln(a: f64, x: f64) -> f64 {
    a * x.ln() - x - ln_gamma(a)
}

/// P(a, x) = xᵃe⁻ˣ/Γ(a) Σₖ xᵏ/(a(a+1)…(a+k)); converges in O(√a) terms near x ≈ a.
fn gamma_series(a: f64, x: f64) -> f64 {
    let mut ap = a;
    let mut del = 1.0 / a;
    let mut sum = del;
    for _ in 0..1_000_000 {
        ap += 1.0;
        del *= x / ap;
        sum += del;
        if del.abs() < sum.abs() * 1e-16 {
            break;
        }
    }
    (sum.ln() + gamma_prefactor_ln(a, x)).exp().min(1.0)
}

/// Q(a, x) by the Legendre continued fraction, modified Lentz evaluation (x ≥ a + 1).
fn gamma_cf(a: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let mut b = x + 1.0 - a;
    let mut c = 1.0 / TINY;
    let mut d = 1.0 / b;
    let mut h = d;
    for i in 1..1_000_000 {
        let an = -(i as f64) * (i as f64 - a);
        b += 2.0;
        d = an * d + b;
        if d.abs() < TINY {
            d = TINY;
        }
        c = b + an / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-16 {
            break;
        }
    }
    (h.ln() + gamma_prefactor_ln(a, x)).exp().min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::excessive_precision)]
    fn p_values_match_reference() {
        // References from mpmath at 30 digits.
        let cases = [
            (3.841458820694124, 1.0, 0.0500000000000000574),
            (18.307038053275146, 10.0, 0.0500000000000000067),
            (200.0, 10.0, 1.6139305336977304790e-37),
            (10233.75, 10000.0, 0.0499992083855754070),
            (11000.0, 10000.0, 3.61832955809647927e-12),
            (9800.0, 10000.0, 0.922055043773486086),
            (0.5, 3.0, 0.918891411654675859),
            (1e-3, 1.0, 0.974772879369960388),
        ];
        for (x, k, want) in cases {
            let got = chi2_p_value(x, k);
            assert!((got - want).abs() <= 1e-9 * want, "x={x} k={k}: {got:e} vs {want:e}");
        }
        assert_eq!(chi2_p_value(0.0, 5.0), 1.0);
        assert!((ln_gamma(0.5) - PI.sqrt().ln()).abs() < 1e-14);
        assert!((ln_gamma(10.0) - 362880f64.ln()).abs() < 1e-13);
        assert!((regularized_gamma_p(2.0, 3.0) + regularized_gamma_q(2.0, 3.0) - 1.0).abs() < 1e-15);
    }
}
