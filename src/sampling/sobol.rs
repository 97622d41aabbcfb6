//! Owen-scrambled Sobol' points, dimensions 0–3: bit for bit the values of the `sobol_burley`
//! crate's `sample_4d(index, 0, seed)` (Burley 2020, "Practical Hash-based Owen Scrambling"),
//! from the crate's own direction vectors and hashes, but with the Sobol' matrix product taken
//! from a table instead of a loop over the index's bits. The sampler pads: every set of four
//! dimensions is these four with a seed of its own (see `Sequence::sobol_set`).
//!
//! Why a table: `sample_4d` walks the set bits of the shuffled index one by one (about eight
//! data-dependent, badly predicted iterations per call), and was 10 % of a render's time under
//! the batched integrator. The product is linear over GF(2) in the index, so it is the XOR of four
//! 16-entry tables, one per 4-bit nibble of the index's 16 used bits: four loads and three XORs.
//! The table takes 1 KiB, built once from `sobol_burley::parts::sobol_int4_rev` of single nibbles.

use std::sync::OnceLock;

use sobol_burley::parts::{hash, owen_scramble_rev, sobol_int4_rev, u32_to_f32_norm};

/// Sample indices the table covers (the crate's limit): 2¹⁶.
pub const MAX_INDEX: u32 = 1 << 16;

/// `TABLE[q][v]` = the Sobol' product (bit-reversed, as the crate keeps it) of dimensions 0–3
/// for an index whose only non-zero nibble is nibble q (q = 0 the top one of the 16 used bits)
/// with value v.
type Table = [[[u32; 4]; 16]; 4];

fn table() -> &'static Table {
    static TABLE: OnceLock<Table> = OnceLock::new();
    TABLE.get_or_init(|| {
        std::array::from_fn(|q| std::array::from_fn(|v| sobol_int4_rev((v as u32) << (28 - 4 * q), 0).into()))
    })
}

/// The hashes every sample of one seed's sequence shares: the index shuffle's and each
/// dimension's scramble seed, five of the crate's hashes. Computed once for a run of samples
/// of one seed (a pixel's set of dimensions), they leave a sample two scrambles a dimension.
#[derive(Clone, Copy, Debug)]
pub struct Scrambles {
    index: u32,
    dims: [u32; 4],
}

impl Scrambles {
    /// The scramble seeds of `seed`'s sequence.
    #[inline]
    pub fn new(seed: u32) -> Self {
        const SALT: [u32; 4] = [0x912f_69ba, 0x174f_18ab, 0x691e_72ca, 0xb40c_c1b8];
        let base = seed.wrapping_mul(0x9c8f_2d3b);
        Scrambles { index: hash(seed ^ 0x79c6_8e4a), dims: SALT.map(|s| hash(base ^ s)) }
    }

    /// Dimensions 0–3 of sample `index` < 2¹⁶ (the caller checks):
    /// `sobol_burley::sample_4d(index, 0, seed)` bit for bit. The crate's first Owen scramble
    /// shuffles the bit-reversed index, the same for every dimension; its top 16 bits pick the
    /// table's nibbles.
    #[inline]
    pub fn sample(&self, index: u32) -> [f32; 4] {
        let shuffled = owen_scramble_rev(index.reverse_bits(), self.index);
        let t = table();
        let i = (shuffled >> 16) as usize;
        let (a, b, c, d) = (&t[0][i >> 12], &t[1][(i >> 8) & 15], &t[2][(i >> 4) & 15], &t[3][i & 15]);
        std::array::from_fn(|k| {
            let sobol = a[k] ^ b[k] ^ c[k] ^ d[k];
            u32_to_f32_norm(owen_scramble_rev(sobol, self.dims[k]).reverse_bits())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equals_the_crates_sample_4d_bit_for_bit() {
        let mut rng = crate::sampling::xorshift::XorShift64::new(0x5_0b01);
        for k in 0..200_000u32 {
            let index = if k < 4096 { k } else { (rng.next_u64() % MAX_INDEX as u64) as u32 };
            let seed = rng.next_u64() as u32;
            let want = sobol_burley::sample_4d(index, 0, seed);
            let got = Scrambles::new(seed).sample(index);
            assert_eq!(got.map(f32::to_bits), want.map(f32::to_bits), "index {index}, seed {seed}");
        }
    }
}
