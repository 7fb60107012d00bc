//! The builder's one pass over each trajectory: it screens the values while it writes the
//! blocks, undoes a refused trajectory even after some of its blocks were multiplied, and
//! leaves the exact checks to decide for values near overflow.

mod common;

use common::{random_adv, random_q, rel_diff};
use lstdq::{
    AdvantageTrajectory, EpisodeEnd, LstdError, LstdParams, QTrajectory, RecursiveLstdq,
    StatisticsBuilder,
};

/// A entry by entry, column-major, then b.
fn numbers(s: &lstdq::Statistics) -> Vec<f64> {
    let q = s.dim();
    (0..q)
        .flat_map(|j| (0..q).map(move |i| (i, j)))
        .map(|(i, j)| s.a()[(i, j)])
        .chain(s.b().iter().copied())
        .collect()
}

fn params() -> LstdParams {
    LstdParams::new(0.95, 0.8, 1e-3).unwrap()
}

/// A trajectory three blocks long whose last reward is NaN: its first blocks were multiplied
/// before the bad value was read, yet the builder ends as if it had never been offered, to the
/// bit. The trajectory before it fills exactly one block, so the accepted trajectories take
/// the same arithmetic path in both builders.
#[test]
fn a_refused_long_trajectory_is_undone_after_its_blocks_were_multiplied() {
    let q = 3;
    let good = random_q(5, q, 300);
    let long = random_q(6, q, 1000);
    let mut bad_rewards = long.rewards.clone();
    *bad_rewards.last_mut().unwrap() = f64::NAN;
    let good_traj = QTrajectory::new(q, &good.features, &good.rewards, EpisodeEnd::Truncated)
        .with_rho(&good.rho);
    let bad_traj = QTrajectory::new(q, &long.features, &bad_rewards, EpisodeEnd::Truncated)
        .with_rho(&long.rho);

    let mut offered = StatisticsBuilder::new(q, params())
        .unwrap()
        .with_block_columns(300)
        .unwrap();
    let mut never = StatisticsBuilder::new(q, params())
        .unwrap()
        .with_block_columns(300)
        .unwrap();
    offered.add(&good_traj).unwrap();
    never.add(&good_traj).unwrap();
    let err = offered.add(&bad_traj).unwrap_err();
    assert!(
        matches!(
            err,
            LstdError::NonFinite {
                trajectory: 1,
                step: 999,
                what: "reward",
                ..
            }
        ),
        "{err:?}"
    );
    offered.add(&good_traj).unwrap();
    never.add(&good_traj).unwrap();
    assert_eq!(offered.finish(), never.finish());
}

/// The same for LSTD-Q(lambda), with the bad value in the features: an infinite advantage
/// feature in the second block. The block the refused trajectory shared with the one before it
/// was multiplied in two parts, so the statistics agree up to the order of summation: to 1e-13
/// relative (sums of about 1000 products of numbers below 1 in magnitude; rounding gives about
/// 1e-16 per term).
#[test]
fn a_refused_advantage_trajectory_is_undone() {
    let (p, m) = (2, 3);
    let good = random_adv(7, p, m, 40);
    let long = random_adv(8, p, m, 700);
    let mut bad_adv = long.adv.clone();
    bad_adv[450 * m + 1] = f64::INFINITY;
    let good_traj = AdvantageTrajectory::new(
        p,
        &good.psi,
        m,
        &good.adv,
        &good.rewards,
        EpisodeEnd::Terminal,
    )
    .with_rho(&good.rho);
    let bad_traj = AdvantageTrajectory::new(
        p,
        &long.psi,
        m,
        &bad_adv,
        &long.rewards,
        EpisodeEnd::Terminal,
    )
    .with_rho(&long.rho);
    let mut offered = StatisticsBuilder::new(p + m, params())
        .unwrap()
        .with_block_columns(256)
        .unwrap();
    let mut never = StatisticsBuilder::new(p + m, params())
        .unwrap()
        .with_block_columns(256)
        .unwrap();
    offered.add_advantage(&good_traj).unwrap();
    never.add_advantage(&good_traj).unwrap();
    let err = offered.add_advantage(&bad_traj).unwrap_err();
    assert!(
        matches!(
            err,
            LstdError::NonFinite {
                trajectory: 1,
                step: 450,
                what: "advantage feature",
                ..
            }
        ),
        "{err:?}"
    );
    offered.add_advantage(&good_traj).unwrap();
    never.add_advantage(&good_traj).unwrap();
    let (o, n) = (offered.finish(), never.finish());
    assert_eq!(o.trajectories(), 2);
    assert_eq!(o.samples(), n.samples());
    let diff = rel_diff(&numbers(&o), &numbers(&n));
    assert!(diff < 1e-13, "relative difference {diff:e}");
}

/// Features of size 2^500 (about 3e150): the screen's bound (about 1e300 times the trajectory's
/// length) fails, the exact bound (below the largest finite number) passes, so the trajectory
/// is accumulated after the exact checks. A is bilinear and b linear in the features, and
/// scaling by a power of two commutes with rounding, so the statistics must be exactly 2^1000
/// and 2^500 times those of the unscaled trajectory.
#[test]
fn values_near_overflow_are_decided_by_the_exact_checks() {
    let q = 2;
    let t = 20;
    let small = random_q(9, q, t);
    let scale = 2f64.powi(500);
    let big: Vec<f64> = small.features.iter().map(|v| v * scale).collect();
    // rho = 1 and no restarts keep the exact bound small enough: |z| <= 20 |phi|.
    let unscaled = QTrajectory::new(q, &small.features, &small.rewards, EpisodeEnd::Truncated);
    let scaled = QTrajectory::new(q, &big, &small.rewards, EpisodeEnd::Truncated);
    let mut b_small = StatisticsBuilder::new(q, params()).unwrap();
    let mut b_big = StatisticsBuilder::new(q, params()).unwrap();
    b_small.add(&unscaled).unwrap();
    b_big.add(&scaled).unwrap();
    let (s, l) = (b_small.finish(), b_big.finish());
    assert_eq!(l.trajectories(), 1);
    for i in 0..q {
        for j in 0..q {
            assert_eq!(l.a()[(i, j)], s.a()[(i, j)] * scale * scale, "A[{i},{j}]");
        }
        assert_eq!(l.b()[i], s.b()[i] * scale, "b[{i}]");
    }
}

/// A feature beyond sqrt(f64::MAX) (about 1.3e154) whose trace weight is zero or tiny: the
/// products stay finite, so the trajectory is valid. The batch builder's screen (L1 norms)
/// accepts it, and so must the exact checks, which the recursive critic runs on every
/// trajectory: their Euclidean norm once squared the entries and overflowed, and refused it.
/// With a weight of one the trace itself is beyond sqrt(f64::MAX), and both refuse.
#[test]
fn features_beyond_the_square_root_of_the_largest_number_are_judged_alike() {
    let params = params();
    let features = [1e200, 0.0, 0.0, 0.0];
    let rewards = [0.5];
    for rho0 in [0.0, 1e-190] {
        let rho = [rho0, 1.0];
        let t = QTrajectory::new(2, &features, &rewards, EpisodeEnd::Truncated).with_rho(&rho);
        let mut batch = StatisticsBuilder::new(2, params).unwrap();
        batch.add(&t).unwrap();
        let stats = batch.finish();
        assert_eq!(stats.trajectories(), 1);
        // A = z_0 d_0' with z_0 = rho_0 phi_0 and d_0 = phi_0 (phi_1 = 0): finite.
        assert_eq!(stats.a()[(0, 0)], rho0 * 1e200 * 1e200);
        let mut recursive = RecursiveLstdq::new(2, params).unwrap();
        let added = recursive.add(&t);
        assert!(
            !matches!(added, Err(LstdError::TraceOverflow { .. })),
            "rho_0 = {rho0}: the exact checks refused finite products: {added:?}"
        );
    }
    let rho = [1.0, 1.0];
    let t = QTrajectory::new(2, &features, &rewards, EpisodeEnd::Truncated).with_rho(&rho);
    let mut batch = StatisticsBuilder::new(2, params).unwrap();
    assert!(matches!(
        batch.add(&t),
        Err(LstdError::TraceOverflow { step: 0, .. })
    ));
    let mut recursive = RecursiveLstdq::new(2, params).unwrap();
    assert!(matches!(
        recursive.add(&t),
        Err(LstdError::TraceOverflow { step: 0, .. })
    ));
}

/// How the screen refuses a bad importance ratio or start weight: it tests each rho_t and g_t
/// for `>= 0` only (NaN fails the comparison), and an infinite one makes the trace weight c_t
/// infinite or NaN for good, which the screened total and the last c_t's `is_finite` catch.
/// This checks that argument at every position (rho_T of a Q-trajectory included), for both
/// views, at fixed dimensions (up to 8) and general ones (9 and 10, either part of an
/// advantage trajectory), under both restart conventions, with gamma lambda = 0, with all-zero
/// features (where c_t |phi_t|_1 is infinity times 0) and with a zero weight next to the bad one
/// (where c_t is infinity times 0). The exact check must name the step. The builder, which may
/// already hold a trajectory, must end as if the bad one had never been offered: to the bit
/// when the bad one multiplied no block, else up to the order of summation (1e-13 relative,
/// as in `a_refused_advantage_trajectory_is_undone`).
mod bad_weights {
    use super::*;
    use lstdq::RestartConvention;
    use off_nac_tests::seeded_config;
    use proptest::prelude::*;

    fn bad_value() -> impl Strategy<Value = f64> {
        prop_oneof![
            Just(f64::INFINITY),
            Just(f64::NAN),
            Just(f64::NEG_INFINITY),
            Just(-1.0),
            Just(-1e-300),
        ]
    }

    proptest! {
        #![proptest_config(seeded_config(512, 31))]

        #[test]
        fn a_bad_rho_or_start_weight_at_any_step_is_refused_and_undone(
            advantage in any::<bool>(),
            // q for a Q-trajectory; p and m (each up to 10) for an advantage trajectory.
            dims in (1usize..=10, 1usize..=10),
            t_len in 1usize..40,
            position in 0usize..=40,
            in_rho in any::<bool>(),
            bad in bad_value(),
            zero_next_to_it in any::<bool>(),
            literal in any::<bool>(),
            lambda in prop_oneof![Just(0.0), 0.0f64..=1.0],
            zero_features in any::<bool>(),
            terminal in any::<bool>(),
            block in 1usize..50,
            prior_len in 0usize..40,
            seed in 0u64..1000,
        ) {
            let restart = if literal {
                RestartConvention::Algorithm1Literal
            } else {
                RestartConvention::StateRestart
            };
            let params = LstdParams::new(0.9, lambda, 1e-3).unwrap().with_restart(restart);
            let end = if terminal { EpisodeEnd::Terminal } else { EpisodeEnd::Truncated };
            let (p, m) = dims;
            let dim = if advantage { p + m } else { p };
            // A Q-trajectory's rho has T + 1 entries (rho_T weighs the last difference).
            let steps_with_rho = if advantage { t_len } else { t_len + 1 };
            let step = if in_rho { position % steps_with_rho } else { position % t_len };
            let builder = || {
                StatisticsBuilder::new(dim, params)
                    .unwrap()
                    .with_block_columns(block)
                    .unwrap()
            };
            let (mut offered, mut never) = (builder(), builder());
            let good_q = random_q(seed, dim, t_len);
            let good_adv = random_adv(seed, p, m, t_len);
            let zero = |x: &[f64]| -> Vec<f64> {
                if zero_features { vec![0.0; x.len()] } else { x.to_vec() }
            };
            let (features, psi, adv) = (zero(&good_q.features), zero(&good_adv.psi), zero(&good_adv.adv));
            let (mut rho, mut g) = if advantage {
                (good_adv.rho.clone(), good_adv.g.clone())
            } else {
                (good_q.rho.clone(), good_q.g.clone())
            };
            if in_rho {
                rho[step] = bad;
                if zero_next_to_it && step < t_len {
                    // c_{t-1} + g_t = 0 (or rho_{t-1} c_{t-2} + g_{t-1} = 0), so that an
                    // infinite rho_t meets a zero.
                    g[step] = 0.0;
                    if step > 0 {
                        rho[step - 1] = 0.0;
                        g[step - 1] = 0.0;
                    }
                }
            } else {
                g[step] = bad;
                if zero_next_to_it {
                    rho[step] = 0.0;
                }
            }
            if prior_len > 0 {
                if advantage {
                    let prior_adv = random_adv(seed + 1, p, m, prior_len);
                    let view = AdvantageTrajectory::new(p, &prior_adv.psi, m, &prior_adv.adv, &prior_adv.rewards, end)
                        .with_rho(&prior_adv.rho);
                    offered.add_advantage(&view).unwrap();
                    never.add_advantage(&view).unwrap();
                } else {
                    let prior = random_q(seed + 1, dim, prior_len);
                    let view = QTrajectory::new(dim, &prior.features, &prior.rewards, end)
                        .with_rho(&prior.rho);
                    offered.add(&view).unwrap();
                    never.add(&view).unwrap();
                }
            }
            let rewards = if advantage { &good_adv.rewards } else { &good_q.rewards };
            let result = if advantage {
                let bad_view = AdvantageTrajectory::new(p, &psi, m, &adv, rewards, end)
                    .with_rho(&rho)
                    .with_start_weights(&g);
                let result = offered.add_advantage(&bad_view);
                let view = AdvantageTrajectory::new(p, &psi, m, &adv, rewards, end)
                    .with_rho(&good_adv.rho)
                    .with_start_weights(&good_adv.g);
                offered.add_advantage(&view).unwrap();
                never.add_advantage(&view).unwrap();
                result
            } else {
                let bad_view = QTrajectory::new(dim, &features, rewards, end)
                    .with_rho(&rho)
                    .with_start_weights(&g);
                let result = offered.add(&bad_view);
                let view = QTrajectory::new(dim, &features, rewards, end)
                    .with_rho(&good_q.rho)
                    .with_start_weights(&good_q.g);
                offered.add(&view).unwrap();
                never.add(&view).unwrap();
                result
            };
            match result {
                Err(LstdError::InvalidRho { trajectory, step: s, .. }) if in_rho => {
                    prop_assert_eq!(s, step);
                    prop_assert_eq!(trajectory, usize::from(prior_len > 0));
                }
                Err(LstdError::InvalidStartWeight { trajectory, step: s, .. }) if !in_rho => {
                    prop_assert_eq!(s, step);
                    prop_assert_eq!(trajectory, usize::from(prior_len > 0));
                }
                other => prop_assert!(false, "expected the step {} refused, got {:?}", step, other),
            }
            let (o, n) = (offered.finish(), never.finish());
            prop_assert_eq!(o.trajectories(), n.trajectories());
            prop_assert_eq!(o.samples(), n.samples());
            let (o, n) = (numbers(&o), numbers(&n));
            // The columns the prior trajectory left in a partly filled block are multiplied
            // early when the bad one fills that block; otherwise nothing differs.
            let left = prior_len % block;
            if left == 0 || left + t_len < block {
                let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                prop_assert_eq!(bits(&o), bits(&n));
            } else {
                let diff = rel_diff(&o, &n);
                prop_assert!(diff < 1e-13, "relative difference {:e}", diff);
            }
        }
    }
}
