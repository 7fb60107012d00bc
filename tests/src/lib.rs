//! The workspace's cross-crate property tests, and the helpers that every test suite shares.
//!
//! `tests/` holds what no single crate can test alone: the paper's Propositions 1 and 2 on
//! exactly enumerated small MDPs (`tests/propositions.rs`), which state what the critics of
//! `lstdq` must compute for the actor above them, and the actor-critic identities
//! (`tests/actor_critic.rs`): the natural gradient that `nac` computes for the policies of
//! `hier-policy` equals the solution of `lstdq`'s critic built directly from the same
//! trajectories. The propositions stay here rather than in `crates/lstdq/tests/` because they
//! are the paper's claims about the whole method; `lstdq`'s own tests check its views, its
//! errors and its regressions.
//!
//! This library holds the helpers every suite shares, so that each measures closeness the same
//! way ([`rel_diff`]) and runs its property tests reproducibly ([`seeded_config`]); `lstdq`'s
//! tests use it as a dev-dependency. It depends on `faer` and `proptest` only.

use faer::MatRef;
use proptest::test_runner::{Config, RngSeed};

/// A proptest configuration with `cases` cases drawn from the fixed seed `seed`, and no
/// failure-persistence files: every run of a property test checks the same cases, so a
/// failure reproduces and a pass cannot be luck of the day.
pub fn seeded_config(cases: u32, seed: u64) -> Config {
    Config {
        cases,
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(seed),
        ..Config::default()
    }
}

/// The norm-wise relative difference `max_i |a_i - b_i| / max_i |b_i|`: the largest
/// difference measured against the size of the reference `b`.
///
/// The scale is floored at the smallest positive normal `f64`, and nowhere higher, so the
/// result is always relative: two all-zero vectors compare as equal (0 / floor = 0), and any
/// difference from an all-zero reference is enormous. A floor at 1, which an earlier copy of
/// this helper had, silently turns the comparison into an absolute one whenever the
/// reference is smaller than 1, so that a check at 1e-9 of statistics of size 1e-6 would
/// accept a 0.1% error. A test whose reference may be exactly zero with rounding noise in `a`
/// has to say so with its own absolute tolerance.
///
/// Panics when the lengths differ: that is a mistake in the test, not a small difference.
pub fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "rel_diff of vectors of different lengths");
    let scale = b.iter().fold(f64::MIN_POSITIVE, |m, v| m.max(v.abs()));
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / scale
}

/// The entries of `m` column by column, for comparing matrices with [`rel_diff`].
pub fn mat_vec(m: MatRef<'_, f64>) -> Vec<f64> {
    let mut out = Vec::with_capacity(m.nrows() * m.ncols());
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            out.push(m[(i, j)]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rel_diff_is_relative_at_every_scale() {
        assert_eq!(rel_diff(&[0.0, 0.0], &[0.0, 0.0]), 0.0);
        assert_eq!(rel_diff(&[2.0, 1.0], &[2.0, 4.0]), 0.75);
        // The same 1% error reads as 1% for a reference of size 1e-6, not as 1e-8.
        let small = rel_diff(&[1.01e-6], &[1e-6]);
        assert!((small - 0.01).abs() < 1e-12, "{small}");
        assert!(rel_diff(&[1e-300], &[0.0]) > 1.0);
    }
}
