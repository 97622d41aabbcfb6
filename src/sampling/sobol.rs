//! Owen-scrambled Sobol' points four dimensions at a time: bit for bit the values of the
//! `sobol_burley` crate's `sample_4d` (Burley 2020, "Practical Hash-based Owen Scrambling"), from
//! the crate's own direction vectors and hashes, but with the Sobol' matrix product taken from
//! tables instead of a loop over the index's bits.
//!
//! Why: `sample_4d` walks the set bits of the shuffled index one by one (about eight
//! data-dependent, badly predicted iterations per call), and was 10 % of a render's time under
//! the batched integrator. The product is linear over GF(2) in the index, so it is the XOR of four
//! 16-entry tables, one per 4-bit nibble of the index's 16 used bits: four loads and three XORs.
//! The tables of all 64 four-dimension sets take 64 KiB (1 KiB per set), built once from
//! `sobol_burley::parts::sobol_int4_rev` of single nibbles.

use std::sync::OnceLock;

use sobol_burley::parts::{hash, owen_scramble_rev, sobol_int4_rev, u32_to_f32_norm};
use sobol_burley::NUM_DIMENSION_SETS_4D;

/// Sample indices the table covers (the crate's limit): 2¹⁶.
pub const MAX_INDEX: u32 = 1 << 16;

/// Four-dimension sets the table covers: 64 (dimensions 0..256).
pub const SETS: u32 = NUM_DIMENSION_SETS_4D;

/// `TABLE[set][q][v]` = the Sobol' product (bit-reversed, as the crate keeps it) of an index
/// whose only non-zero nibble is nibble q (q = 0 the top one of the 16 used bits) with value v.
type Table = Vec<[[[u32; 4]; 16]; 4]>;

fn table() -> &'static Table {
    static TABLE: OnceLock<Table> = OnceLock::new();
    TABLE.get_or_init(|| {
        (0..SETS)
            .map(|set| {
                std::array::from_fn(|q| std::array::from_fn(|v| sobol_int4_rev((v as u32) << (28 - 4 * q), set).into()))
            })
            .collect()
    })
}

/// The shuffled, bit-reversed index of sample `index` in the sequence of `seed`: the crate's
/// first Owen scramble, the same for every dimension of a sample (compute it once per sample).
#[inline]
pub fn shuffled_index(index: u32, seed: u32) -> u32 {
    owen_scramble_rev(index.reverse_bits(), hash(seed ^ 0x79c6_8e4a))
}

/// Dimensions 4·set .. 4·set + 3 of the sample whose [`shuffled_index`] is `shuffled` in the
/// sequence of `seed`: equal to `sobol_burley::sample_4d(index, set, seed)` for index < 2¹⁶ and
/// set < [`SETS`] (the caller checks both).
#[inline]
pub fn sample_4d(shuffled: u32, set: u32, seed: u32) -> [f32; 4] {
    let t = &table()[set as usize];
    let i = (shuffled >> 16) as usize;
    let (a, b, c, d) = (&t[0][i >> 12], &t[1][(i >> 8) & 15], &t[2][(i >> 4) & 15], &t[3][i & 15]);
    const SALT: [u32; 4] = [0x912f_69ba, 0x174f_18ab, 0x691e_72ca, 0xb40c_c1b8];
    let base = seed.wrapping_mul(0x9c8f_2d3b) ^ set;
    std::array::from_fn(|k| {
        let sobol = a[k] ^ b[k] ^ c[k] ^ d[k];
        u32_to_f32_norm(owen_scramble_rev(sobol, hash(base ^ SALT[k])).reverse_bits())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equals_the_crates_sample_4d_bit_for_bit() {
        let mut rng = crate::sampling::xorshift::XorShift64::new(0x5_0b01);
        for k in 0..200_000u32 {
            let index = if k < 4096 { k } else { (rng.next_u64() % MAX_INDEX as u64) as u32 };
            let set = k % SETS;
            let seed = rng.next_u64() as u32;
            let want = sobol_burley::sample_4d(index, set, seed);
            let got = sample_4d(shuffled_index(index, seed), set, seed);
            assert_eq!(got.map(f32::to_bits), want.map(f32::to_bits), "index {index}, set {set}, seed {seed}");
        }
    }
}
