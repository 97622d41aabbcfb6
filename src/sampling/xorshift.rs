//! Marsaglia's xorshift64 (shifts 13, 7, 17): a tiny deterministic stream for procedural scenes,
//! benchmark rays and test inputs. Not one of the renderer's samplers (those are
//! [`super::PixelSampler`]'s), and not for statistics that need a good generator (PCG32 is).

/// The xorshift64 state; `XorShift64::new(s)` with s ≠ 0 (a zero state only ever gives zeros).
#[derive(Clone, Debug)]
pub struct XorShift64(u64);

impl XorShift64 {
    /// A stream starting from state `seed`.
    pub const fn new(seed: u64) -> Self {
        XorShift64(seed)
    }

    /// x ^= x << 13; x ^= x >> 7; x ^= x << 17.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }

    /// The top 24 bits as a uniform f32 in [0,1).
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// The top 53 bits as a uniform f64 in [0,1).
    #[inline]
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_published_recurrence() {
        // The first outputs of x ^= x<<13, x>>7, x<<17 from 1, computed by hand.
        let mut r = XorShift64::new(1);
        let a = 1u64 ^ (1 << 13);
        let a = a ^ (a >> 7);
        let a = a ^ (a << 17);
        assert_eq!(r.next_u64(), a);
        let u = XorShift64::new(0x2545_f491_4f6c_dd1d).next_f32();
        assert!((0.0..1.0).contains(&u));
        assert_eq!(XorShift64::new(0).next_u64(), 0);
    }
}
