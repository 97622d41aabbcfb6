//! Radical inverses in prime bases, the digits of the Halton sequence: plain, and with each digit
//! permuted by a hash (random digit scrambling).

use super::distribution::ONE_MINUS_EPSILON;
use super::hash::{hash2, permute};

const fn first_primes<const N: usize>() -> [u32; N] {
    let mut out = [0u32; N];
    let mut count = 0;
    let mut c = 2u32;
    while count < N {
        let mut d = 2;
        let mut prime = true;
        while d * d <= c {
            if c.is_multiple_of(d) {
                prime = false;
                break;
            }
            d += 1;
        }
        if prime {
            out[count] = c;
            count += 1;
        }
        c += 1;
    }
    out
}

/// Bases of the Halton dimensions: dimension d uses `PRIMES[d]`; beyond, hashed random values.
pub const PRIMES: [u32; 128] = first_primes::<128>();

/// Radical inverse of `a` in `base` with digit j permuted by Kensler's permute seeded by
/// (seed, j) — Matoušek's random digit scrambling; digits continue past the index's own
/// (permuted zeros) until they no longer change an f32.
pub fn scrambled_radical_inverse(base: u32, mut a: u64, seed: u64) -> f32 {
    let b = base as u64;
    let inv_base = 1.0 / base as f64;
    let mut inv_base_m = 1.0f64;
    let mut reversed = 0u64;
    let mut j = 0u64;
    // 2⁻²⁷ is below the f32 resolution of [0,1); reversed < base^k stays far below 2⁶⁴.
    while inv_base_m > 1.0 / 134_217_728.0 {
        let next = a / b;
        let digit = (a - next * b) as u32;
        let p = (hash2(seed, j) >> 32) as u32;
        reversed = reversed * b + permute(digit, base, p) as u64;
        inv_base_m *= inv_base;
        a = next;
        j += 1;
    }
    ((reversed as f64 * inv_base_m) as f32).min(ONE_MINUS_EPSILON)
}

/// Plain radical inverse Φ_b(a) = Σ digitⱼ b^−(j+1).
pub fn radical_inverse(base: u32, mut a: u64) -> f32 {
    let b = base as u64;
    let inv_base = 1.0 / base as f64;
    let mut inv_base_m = 1.0f64;
    let mut reversed = 0u64;
    while a > 0 {
        let next = a / b;
        reversed = reversed * b + (a - next * b);
        inv_base_m *= inv_base;
        a = next;
    }
    ((reversed as f64 * inv_base_m) as f32).min(ONE_MINUS_EPSILON)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radical_inverse_values() {
        assert_eq!(radical_inverse(2, 1), 0.5);
        assert_eq!(radical_inverse(2, 6), 0.375);
        // 5 = 12₃: digits 2, 1 → 2/3 + 1/9.
        assert!((radical_inverse(3, 5) - (2.0 / 3.0 + 1.0 / 9.0)).abs() < 1e-7);
    }
}
