//! The library edges (issue 14): for inputs a user may pass (huge dimensions, subnormal or
//! huge constants, badly scaled features, wrong lengths), no public function panics, aborts or
//! returns a non-finite number; each returns a typed error or a finite answer.
//! `docs/reliability.md` lists what was tried, before and after.

use lstdq::{
    AdvantageTrajectory, EpisodeEnd, LstdError, LstdParams, QTrajectory, RecursiveInverse,
    RecursiveLstdq, Statistics, StatisticsBuilder,
};
use off_nac_tests::seeded_config;
use proptest::prelude::*;

fn params() -> LstdParams {
    LstdParams::new(0.9, 0.8, 1e-6).unwrap()
}

/// Dimensions whose buffers cannot exist: q^2 doubles beyond memory (100,000 needs 80 GB),
/// or q^2, (q + 1) x blocks and q x q products that overflow `usize`.
const HUGE: [usize; 5] = [100_000, 1 << 20, 1 << 32, 1 << 63, usize::MAX];

#[test]
fn huge_dimensions_are_too_large_not_an_abort() {
    for dim in HUGE {
        let too_large = |r: Result<(), LstdError>, what: &str| match r {
            Err(LstdError::TooLarge { dim: d, .. }) => assert_eq!(d, dim, "{what}"),
            other => panic!("{what}({dim}): {other:?}"),
        };
        too_large(
            RecursiveInverse::new(dim, 1.0).map(|_| ()),
            "RecursiveInverse::new",
        );
        too_large(
            RecursiveLstdq::new(dim, params()).map(|_| ()),
            "RecursiveLstdq::new",
        );
        too_large(
            StatisticsBuilder::new(dim, params()).map(|_| ()),
            "StatisticsBuilder::new",
        );
        too_large(Statistics::zeros(dim).map(|_| ()), "Statistics::zeros");
    }
    // Huge block widths are refused the same way, and the builder is not half changed.
    let builder = StatisticsBuilder::new(3, params()).unwrap();
    assert!(matches!(
        builder.with_block_columns(usize::MAX / 2),
        Err(LstdError::TooLarge { .. })
    ));
}

#[test]
fn zero_dimension_is_refused_at_construction() {
    assert_eq!(
        StatisticsBuilder::new(0, params()).err(),
        Some(LstdError::ZeroDimension)
    );
    assert_eq!(
        RecursiveInverse::new(0, 1.0).err(),
        Some(LstdError::ZeroDimension)
    );
}

#[test]
fn a_wrapped_around_feature_length_does_not_pass_the_checks() {
    // p + m overflows: the sum saturates and no critic has that dimension.
    let t = AdvantageTrajectory::new(usize::MAX, &[], 3, &[], &[1.0], EpisodeEnd::Truncated);
    assert_eq!(t.dim(), usize::MAX);
    let mut builder = StatisticsBuilder::new(2, params()).unwrap();
    assert!(matches!(
        builder.add_advantage(&t),
        Err(LstdError::DimensionMismatch { .. })
    ));
}

#[test]
fn subnormal_delta_is_refused_by_the_recursive_inverse() {
    for delta in [1e-320, f64::MIN_POSITIVE / 4.0, 5e-324] {
        match RecursiveInverse::new(2, delta) {
            Err(LstdError::InvalidParameter { name: "delta", .. }) => {}
            other => panic!("delta {delta}: {other:?}"),
        }
        let p = LstdParams::new(0.9, 0.8, delta).unwrap();
        assert!(RecursiveLstdq::new(2, p).is_err());
    }
    // The smallest normal delta is accepted, and the weights of an empty critic are 0.
    let p = LstdParams::new(0.9, 0.8, f64::MIN_POSITIVE).unwrap();
    let critic = RecursiveLstdq::new(2, p).unwrap();
    assert_eq!(critic.weights().unwrap(), vec![0.0, 0.0]);
}

/// Features scaled by 1e150: the Sherman-Morrison inverse cancels to garbage (it returned
/// w = [0, 0] while the true w is about 1e-151 [9.6, 2.0]); the residual check refuses it.
#[test]
fn the_recursive_critic_detects_lost_accuracy() {
    let s = 1e150;
    let features = [s, 0.0, 0.0, s, s, s, 0.0, s];
    let rewards = [1.0, 0.5, 0.2];
    let mut critic = RecursiveLstdq::new(2, params()).unwrap();
    let t = QTrajectory::new(2, &features, &rewards, EpisodeEnd::Truncated);
    critic.add(&t).unwrap();
    match critic.weights() {
        Err(LstdError::LostAccuracy { residual, .. }) => assert!(residual > 1e-6),
        Err(LstdError::IllConditioned { .. }) => {}
        other => panic!("{other:?}"),
    }
    // The same data at scale 1 are solved, and agree with the batch solve.
    let features = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 1.0];
    let t = QTrajectory::new(2, &features, &rewards, EpisodeEnd::Truncated);
    let mut critic = RecursiveLstdq::new(2, params()).unwrap();
    critic.add(&t).unwrap();
    let mut builder = StatisticsBuilder::new(2, params()).unwrap();
    builder.add(&t).unwrap();
    let batch = builder.finish().solve(1e-6).unwrap().w;
    let recursive = critic.weights().unwrap();
    assert!(off_nac_tests::rel_diff(&recursive, &batch) < 1e-8);
}

#[test]
fn huge_rewards_blame_the_rewards_not_the_ratios() {
    let mut builder = StatisticsBuilder::new(1, params()).unwrap();
    let t = QTrajectory::new(1, &[1.0, 1.0, 1.0], &[1e308, 1e308], EpisodeEnd::Truncated);
    match builder.add(&t) {
        Err(e @ LstdError::ProductOverflow { .. }) => {
            let message = e.to_string();
            assert!(message.contains("rewards"), "{message}");
            assert!(!message.contains("importance ratios"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    // Huge ratios still blame the ratios.
    let rho = [1e200, 1e200, 1.0];
    let t =
        QTrajectory::new(1, &[1.0, 1.0, 1.0], &[1.0, 1.0], EpisodeEnd::Truncated).with_rho(&rho);
    assert!(matches!(
        builder.add(&t),
        Err(LstdError::TraceOverflow { .. })
    ));
}

/// A value from the whole range of f64: signs, zero, subnormal, tiny, ordinary, huge,
/// and (rarely) NaN and infinity.
fn wide() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -3.0f64..3.0,
        2 => (-300i32..300).prop_map(|e| 10f64.powi(e)),
        2 => (-300i32..300).prop_map(|e| -(10f64.powi(e))),
        1 => Just(0.0),
        1 => Just(5e-324),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
    ]
}

fn finite_or_err(r: Result<Vec<f64>, LstdError>) -> Result<(), TestCaseError> {
    if let Ok(w) = r {
        prop_assert!(w.iter().all(|v| v.is_finite()), "non-finite w {w:?}");
    }
    Ok(())
}

proptest! {
    #![proptest_config(seeded_config(300, 14))]

    /// Any trajectory of any length and values: the batch and the recursive critic return a
    /// finite w or a typed error, and never panic.
    #[test]
    fn no_panic_and_no_non_finite_weights(
        q in 1usize..4,
        features in proptest::collection::vec(wide(), 0..24),
        rewards in proptest::collection::vec(wide(), 0..6),
        rho in proptest::collection::vec(wide(), 0..6),
        use_rho in any::<bool>(),
        gamma in 0.0f64..=1.0,
        lambda in 0.0f64..=1.0,
        delta in wide(),
        terminal in any::<bool>(),
    ) {
        let Ok(p) = LstdParams::new(gamma, lambda, delta) else { return Ok(()); };
        let end = if terminal { EpisodeEnd::Terminal } else { EpisodeEnd::Truncated };
        let mut t = QTrajectory::new(q, &features, &rewards, end);
        if use_rho {
            t = t.with_rho(&rho);
        }
        let mut builder = StatisticsBuilder::new(q, p).unwrap();
        if builder.add(&t).is_ok() {
            finite_or_err(builder.finish().solve(p.delta()).map(|s| s.w))?;
        }
        if let Ok(mut critic) = RecursiveLstdq::new(q, p) {
            let added = critic.add(&t);
            if added.is_ok() {
                finite_or_err(critic.weights())?;
            }
        }
    }

    /// The recursive inverse under arbitrary rank-one updates: each is applied or refused,
    /// and the weights it gives are finite or refused.
    #[test]
    fn rank_one_updates_never_panic(
        delta in wide(),
        updates in proptest::collection::vec((wide(), wide(), wide(), wide()), 0..6),
    ) {
        let Ok(mut inverse) = RecursiveInverse::new(2, delta) else { return Ok(()); };
        for (a, b, c, d) in updates {
            let _ = inverse.rank_one_update(&[a, b], &[c, d]);
            let mut out = [0.0; 2];
            if inverse.apply(&[1.0, 1.0], &mut out).is_ok() {
                prop_assert!(out.iter().all(|v| v.is_finite()), "apply gave {out:?}");
            }
        }
        prop_assert!(inverse.condition() >= 0.0, "condition {}", inverse.condition());
    }
}
