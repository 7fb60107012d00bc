//! The library edges: for inputs a user may pass (huge dimensions, subnormal or huge
//! constants, badly scaled features, wrong lengths), no public function panics, aborts, hangs
//! or returns a non-finite or inaccurate number; each returns a typed error or a finite
//! answer. The named tests are the cases `docs/reliability.md` lists, before and after; the
//! property tests at the end draw values from the whole range of f64 and lengths around the
//! right ones for every public function of the crate.

use lstdq::{
    AdvantageTrajectory, EpisodeEnd, LstdError, LstdParams, MAX_RECURSIVE_RESIDUAL, MatRef,
    QTrajectory, RecursiveInverse, RecursiveLstdq, RestartConvention, SolveOptions, Statistics,
    StatisticsBuilder, forward,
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

/// The forward reference of eq. 20 read rho and g by index: shorter sequences panicked, and a
/// NaN or negative ratio came back as the weight.
#[test]
fn the_direct_trace_weight_refuses_short_and_bad_sequences() {
    let p = params();
    let direct = forward::trace_weight_direct;
    assert_eq!(
        direct(&p, &[1.0], &[1.0, 0.0, 0.0], 2),
        Err(LstdError::TooShort {
            what: "rho",
            step: 2,
            found: 1
        })
    );
    assert_eq!(
        direct(&p, &[1.0; 3], &[1.0], 2),
        Err(LstdError::TooShort {
            what: "start weights g",
            step: 2,
            found: 1
        })
    );
    assert!(matches!(
        direct(&p, &[1.0; 3], &[1.0; 3], usize::MAX),
        Err(LstdError::TooShort { .. })
    ));
    assert!(matches!(
        direct(&p, &[1.0, f64::NAN], &[1.0, 0.0], 1),
        Err(LstdError::InvalidRho { step: 1, .. })
    ));
    assert!(matches!(
        direct(&p, &[-1.0, 1.0], &[1.0, 0.0], 1),
        Err(LstdError::InvalidRho { step: 0, .. })
    ));
    assert!(matches!(
        direct(&p, &[1.0, 1.0], &[1.0, f64::INFINITY], 1),
        Err(LstdError::InvalidStartWeight { step: 1, .. })
    ));
    assert!(matches!(
        direct(&p, &[1e200; 3], &[1.0, 0.0, 0.0], 2),
        Err(LstdError::TraceOverflow { step: 2, .. })
    ));
    // Entries after step t are not read, and valid ones give eq. 20 and the literal line 7:
    // c_1 = g_0 rho_0 rho_1 + g_1 rho_1 = 2 and g_0 rho_0 rho_1 + g_1 = 1.5.
    assert_eq!(direct(&p, &[0.5, 2.0, f64::NAN], &[1.0, 0.5], 1), Ok(2.0));
    let literal = p.with_restart(RestartConvention::Algorithm1Literal);
    assert_eq!(direct(&literal, &[0.5, 2.0], &[1.0, 0.5], 1), Ok(1.5));
}

/// B = delta + x y' with x = y = 1 is 1 + delta, and B^-1 1 = 1 / (1 + delta). Sherman-Morrison
/// from (delta I)^-1 = 1 / delta subtracts two numbers of size 1 / delta to reach 1, so for a
/// tiny delta the kept inverse is rounding noise: `apply` returned 1.49e284 at delta = 1e-300
/// and 1.00012 at delta = 1e-12, both as `Ok`. The residual of B out = v refuses them.
#[test]
fn the_recursive_inverse_refuses_an_answer_lost_to_cancellation() {
    for delta in [1e-300, 1e-12] {
        let mut inverse = RecursiveInverse::new(1, delta).unwrap();
        inverse.rank_one_update(&[1.0], &[1.0]).unwrap();
        let mut out = [0.0];
        match inverse.apply(&[1.0], &mut out) {
            Err(LstdError::LostAccuracy { residual, .. }) => {
                assert!(
                    residual > MAX_RECURSIVE_RESIDUAL,
                    "delta {delta:e}: {residual:e}"
                )
            }
            other => panic!("delta {delta:e}: {other:?} with out = {out:?}"),
        }
    }
    // At delta = 1e-9 the rounding (the spacing of f64 at 1e9, 1.2e-7) is within the limit:
    // the answer is given, and it is right to that accuracy.
    let mut inverse = RecursiveInverse::new(1, 1e-9).unwrap();
    inverse.rank_one_update(&[1.0], &[1.0]).unwrap();
    let mut out = [0.0];
    inverse.apply(&[1.0], &mut out).unwrap();
    assert!((out[0] - 1.0 / (1.0 + 1e-9)).abs() < 1e-6, "{out:?}");
    // Two dimensions, one of them left at delta = 1e-300: B = diag(1, 1e-300) is refused.
    let mut inverse = RecursiveInverse::new(2, 1e-300).unwrap();
    inverse.rank_one_update(&[1.0, 0.0], &[1.0, 0.0]).unwrap();
    let mut out = [0.0; 2];
    assert!(matches!(
        inverse.apply(&[1.0, 0.0], &mut out),
        Err(LstdError::LostAccuracy { .. } | LstdError::IllConditioned { .. })
    ));
    // A well-conditioned B is solved to rounding: B = I + x y' = [[1, 1], [0, 1.5]].
    let mut inverse = RecursiveInverse::new(2, 1.0).unwrap();
    inverse.rank_one_update(&[1.0, 0.5], &[0.0, 1.0]).unwrap();
    inverse.apply(&[2.0, 1.5], &mut out).unwrap();
    assert!(
        off_nac_tests::rel_diff(&out, &[1.0, 1.0]) < 1e-15,
        "{out:?}"
    );
}

/// y' B^-1 x beyond f64 was refused as a singular update ("the denominator is numerically
/// zero"), which blames the matrix for what is an overflow of the inputs.
#[test]
fn an_overflowing_update_is_an_overflow_not_a_singular_matrix() {
    let mut inverse = RecursiveInverse::new(2, 1.0).unwrap();
    let before = inverse.inverse().to_vec();
    match inverse.rank_one_update(&[1e200, 0.0], &[1e200, 0.0]) {
        Err(e @ LstdError::UpdateOverflow { update: 0, .. }) => {
            assert!(!e.to_string().contains("singular"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(inverse.inverse(), &before[..]);
    assert_eq!(inverse.updates(), 0);
}

#[test]
fn recursive_calls_with_wrong_lengths_are_refused() {
    let inverse = RecursiveInverse::new(2, 1.0).unwrap();
    let mut out = [0.0; 2];
    assert!(matches!(
        inverse.apply(&[1.0], &mut out),
        Err(LstdError::VectorLength { what: "v", .. })
    ));
    assert!(matches!(
        inverse.apply(&[1.0, 1.0], &mut [0.0; 3]),
        Err(LstdError::VectorLength { what: "out", .. })
    ));
    assert!(matches!(
        inverse.apply(&[1.0, f64::NAN], &mut out),
        Err(LstdError::NonFinite { .. })
    ));
    let critic = RecursiveLstdq::new(2, params()).unwrap();
    assert!(matches!(
        critic.weights_into(&mut [0.0; 1]),
        Err(LstdError::VectorLength { what: "out", .. })
    ));
}

/// The forward views computed whatever the numbers gave, infinity included; they now refuse
/// what the builder refuses, with the same error.
#[test]
fn the_forward_views_refuse_what_the_builder_refuses() {
    let ones = [1.0; 8];
    let huge = [1e200; 8];
    let cases: [QTrajectory<'_>; 5] = [
        QTrajectory::new(2, &ones[..6], &[1.0, 1.0], EpisodeEnd::Truncated),
        QTrajectory::new(2, &ones[..5], &[1.0, 1.0], EpisodeEnd::Truncated),
        QTrajectory::new(2, &huge[..6], &[1.0, 1.0], EpisodeEnd::Truncated),
        QTrajectory::new(2, &ones[..6], &[1e308, 1e308], EpisodeEnd::Truncated),
        QTrajectory::new(2, &ones[..6], &[1.0, 1.0], EpisodeEnd::Truncated)
            .with_rho(&[1e300, 1e300, 1.0]),
    ];
    for (i, t) in cases.iter().enumerate() {
        let mut builder = StatisticsBuilder::new(2, params()).unwrap();
        let batch = builder.add(t).err();
        let reference = forward::q_statistics(&params(), t).err();
        assert_eq!(batch, reference, "case {i}");
    }
    let adv = AdvantageTrajectory::new(
        1,
        &huge[..3],
        1,
        &huge[..2],
        &[1.0; 2],
        EpisodeEnd::Truncated,
    );
    let mut builder = StatisticsBuilder::new(2, params()).unwrap();
    assert_eq!(
        builder.add_advantage(&adv).err(),
        forward::advantage_statistics(&params(), &adv).err()
    );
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

/// Lengths around `right`: empty, one short, right, one long, and a few more.
fn around(right: usize) -> impl Strategy<Value = usize> {
    prop_oneof![
        4 => Just(right),
        1 => Just(right.saturating_sub(1)),
        1 => Just(right + 1),
        1 => 0..right + 4,
    ]
}

proptest! {
    #![proptest_config(seeded_config(300, 15))]

    /// The forward reference of eq. 20 with sequences of any length and values and any step t:
    /// a finite weight >= 0 or a typed error.
    #[test]
    fn the_direct_trace_weight_is_finite_or_refused(
        rho in proptest::collection::vec(wide(), 0..6),
        g in proptest::collection::vec(wide(), 0..6),
        t in prop_oneof![4 => 0usize..7, 1 => Just(usize::MAX)],
        literal in any::<bool>(),
    ) {
        let restart = if literal {
            RestartConvention::Algorithm1Literal
        } else {
            RestartConvention::StateRestart
        };
        let p = params().with_restart(restart);
        match forward::trace_weight_direct(&p, &rho, &g, t) {
            Ok(c) => prop_assert!(c.is_finite() && c >= 0.0, "c = {c}"),
            Err(
                LstdError::TooShort { .. }
                | LstdError::InvalidRho { .. }
                | LstdError::InvalidStartWeight { .. }
                | LstdError::TraceOverflow { .. },
            ) => {}
            Err(e) => prop_assert!(false, "unexpected {e}"),
        }
    }

    /// In one dimension B is a number and the exact answer is v / B: whatever delta and
    /// updates, `apply` gives it to the accuracy its residual limit promises, or refuses.
    #[test]
    fn a_recursive_answer_is_accurate_or_refused(
        delta in wide(),
        updates in proptest::collection::vec((wide(), wide()), 0..6),
        v in wide(),
    ) {
        let Ok(mut inverse) = RecursiveInverse::new(1, delta) else { return Ok(()); };
        for (x, y) in updates {
            let _ = inverse.rank_one_update(&[x], &[y]);
        }
        let mut out = [0.0];
        if inverse.apply(&[v], &mut out).is_ok() {
            let expected = v / inverse.matrix()[0];
            prop_assert!(out[0].is_finite());
            if expected.is_finite() {
                let error = (out[0] - expected).abs();
                prop_assert!(
                    error <= 3e-6 * (out[0].abs() + expected.abs()),
                    "B = {:e}: {:e} against {expected:e}", inverse.matrix()[0], out[0]
                );
            }
        }
    }

    /// Every slice of the recursive critic's low-level calls at lengths around q: refused
    /// unless the length is right, never a panic.
    #[test]
    fn recursive_calls_take_only_the_right_lengths(
        q in 1usize..4,
        (x, y, v, out) in (1usize..4).prop_flat_map(|q| (around(q), around(q), around(q), around(q))),
        value in wide(),
    ) {
        let mut inverse = RecursiveInverse::new(q, 1.0).unwrap();
        let (x, y) = (vec![value; x], vec![0.5; y]);
        let (v, mut out) = (vec![1.0; v], vec![0.0; out]);
        let updated = inverse.rank_one_update(&x, &y);
        prop_assert!(updated.is_err() || (x.len() == q && y.len() == q));
        let applied = inverse.apply(&v, &mut out);
        prop_assert!(applied.is_err() || (v.len() == q && out.len() == q));
        if applied.is_ok() {
            prop_assert!(out.iter().all(|o| o.is_finite()));
        }
        let critic = RecursiveLstdq::new(q, params()).unwrap();
        let read = critic.weights_into(&mut out);
        prop_assert!(read.is_err() == (out.len() != q), "{read:?}");
    }

    /// Statistics handed in from outside, of any shape and values, through merge, scale,
    /// solve and split: a finite solution or a typed error.
    #[test]
    fn outside_statistics_solve_finitely_or_refuse(
        (rows, cols, a) in (0usize..4, 0usize..4).prop_flat_map(|(r, c)| {
            (Just(r), Just(c), proptest::collection::vec(wide(), r * c))
        }),
        b in proptest::collection::vec(wide(), 0..4),
        factor in wide(),
        delta in wide(),
        max_condition in wide(),
        split in 0usize..6,
    ) {
        let a = MatRef::from_column_major_slice(&a, rows, cols);
        let Ok(mut stats) = Statistics::from_parts(a, &b) else {
            prop_assert!(rows != b.len() || cols != b.len());
            return Ok(());
        };
        let copy = stats.clone();
        prop_assert!(stats.merge(&copy).is_ok());
        let _ = stats.scale(factor);
        let check = |solved: Result<lstdq::Solution, LstdError>| -> Result<(), TestCaseError> {
            if let Ok(solution) = solved {
                prop_assert!(solution.w.iter().all(|w| w.is_finite()), "{solution:?}");
                prop_assert!(solution.condition >= 1.0 - 1e-12, "{solution:?}");
                let parts = solution.split(split);
                prop_assert_eq!(parts.is_some(), split <= solution.w.len());
            }
            Ok(())
        };
        check(stats.solve(delta))?;
        if let Ok(options) = SolveOptions::new(delta).and_then(|o| o.with_max_condition(max_condition)) {
            check(stats.solve_with(&options))?;
        }
    }

    /// The forward views on any trajectory: finite statistics or a typed error, and whenever
    /// the builder refuses a trajectory, the same error.
    #[test]
    fn the_forward_views_are_finite_or_refused(
        q in 1usize..3,
        features in proptest::collection::vec(wide(), 0..10),
        rewards in proptest::collection::vec(wide(), 0..4),
        rho in proptest::collection::vec(wide(), 0..5),
        g in proptest::collection::vec(wide(), 0..4),
        options in (any::<bool>(), any::<bool>(), any::<bool>()),
    ) {
        let (use_rho, use_g, terminal) = options;
        let end = if terminal { EpisodeEnd::Terminal } else { EpisodeEnd::Truncated };
        let finite = |s: &Statistics| {
            let a = s.a();
            (0..q).all(|j| (0..q).all(|i| a[(i, j)].is_finite()))
                && s.b().iter().all(|v| v.is_finite())
        };
        let mut t = QTrajectory::new(q, &features, &rewards, end);
        if use_rho {
            t = t.with_rho(&rho);
        }
        if use_g {
            t = t.with_start_weights(&g);
        }
        let reference = forward::q_statistics(&params(), &t);
        if let Ok(s) = &reference {
            prop_assert!(finite(s));
        }
        let mut builder = StatisticsBuilder::new(q, params()).unwrap();
        // Compared as text, where a NaN value equals itself.
        if let Err(e) = builder.add(&t) {
            prop_assert_eq!(format!("{:?}", reference.err()), format!("{:?}", Some(e)));
        }
        // The same numbers as an advantage trajectory with p = 1 state feature.
        let p = 1;
        let m = q - 1;
        let t_len = rewards.len();
        let state = &features[..features.len().min(t_len + 1)];
        let advantage = &features[features.len().min(t_len + 1)..];
        let mut t = AdvantageTrajectory::new(p, state, m, advantage, &rewards, end);
        if use_rho {
            t = t.with_rho(&rho);
        }
        if use_g {
            t = t.with_start_weights(&g);
        }
        let reference = forward::advantage_statistics(&params(), &t);
        if let Ok(s) = &reference {
            prop_assert!(finite(s));
        }
        let mut builder = StatisticsBuilder::new(q, params()).unwrap();
        if let Err(e) = builder.add_advantage(&t) {
            prop_assert_eq!(format!("{:?}", reference.err()), format!("{:?}", Some(e)));
        }
    }
}
