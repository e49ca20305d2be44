//! Random streams: one PCG-64 stream per (seed, index), so that every Monte Carlo
//! result is bit-identical whatever the thread count and however a study is split.

use rand_pcg::Pcg64;

/// SplitMix64 finaliser (Steele et al. 2014): a bijective 64-bit mixer.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The PRNG of run `index` in a study with `seed`.
///
/// NOTE: PCG-64 (O'Neill 2014) with a 128-bit state mixed from (seed, index) by
/// SplitMix64 and one fixed increment: distinct runs get unrelated states rather than
/// related streams, and the generator is specified, so results do not change with the
/// `rand` version the way `StdRng` may.
pub fn run_rng(seed: u64, index: u64) -> Pcg64 {
    let a = splitmix64(seed ^ splitmix64(index));
    let b = splitmix64(a ^ 0xD1B5_4A32_D192_ED03);
    Pcg64::new(
        ((a as u128) << 64) | b as u128,
        0x0a02_bdbf_7bb3_c0a7_ac28_fa16_a64a_bf96,
    )
}

/// The PRNG of run `index`'s redraws after a rejected mass-property draw.
///
/// NOTE: a stream of its own (the seed mixed with a fixed tag): a rejection then does
/// not shift the run's later draws (rates, velocity, pointing), so two studies with
/// the same seed share every dispersion but the mass properties run by run, however
/// many draws either rejects — common random numbers (docs/balancing.md).
pub fn retry_rng(seed: u64, index: u64) -> Pcg64 {
    run_rng(splitmix64(seed ^ 0x7265_6a65_6374_6564), index)
}
