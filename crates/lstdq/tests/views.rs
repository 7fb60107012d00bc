//! The backward view (the trace recursion and blocked products) against the forward views, and
//! Sherman-Morrison against the direct solve.

mod common;

use common::{mat_vec, random_adv, random_q, rel_diff};
use lstdq::{
    AdvantageTrajectory, EpisodeEnd, LstdParams, QTrajectory, RecursiveLstdq, RestartConvention,
    StatisticsBuilder, forward,
};
use off_nac_tests::seeded_config;
use proptest::prelude::*;

fn end_of(terminal: bool) -> EpisodeEnd {
    if terminal {
        EpisodeEnd::Terminal
    } else {
        EpisodeEnd::Truncated
    }
}

fn restart_of(literal: bool) -> RestartConvention {
    if literal {
        RestartConvention::Algorithm1Literal
    } else {
        RestartConvention::StateRestart
    }
}

proptest! {
    #![proptest_config(seeded_config(64, 0x5eed_1001))]

    /// Appendix C: on a finite trajectory the backward view equals the forward view of
    /// eq. 15-16 and 20 to rounding (relative 1e-10 of the largest entry).
    #[test]
    fn lstdq_backward_equals_forward(
        seed in any::<u64>(), q in 1usize..6, t in 1usize..40,
        gamma in 0.0f64..=1.0, lambda in 0.0f64..=1.0,
        terminal in any::<bool>(), literal in any::<bool>(), weighted in any::<bool>(),
    ) {
        let data = random_q(seed, q, t);
        let params = LstdParams::new(gamma, lambda, 0.0).unwrap().with_restart(restart_of(literal));
        let mut traj = QTrajectory::new(q, &data.features, &data.rewards, end_of(terminal));
        if weighted {
            traj = traj.with_rho(&data.rho).with_start_weights(&data.g);
        }
        let mut builder = StatisticsBuilder::new(q, params).unwrap();
        builder.add(&traj).unwrap();
        let backward = builder.finish();
        let reference = forward::q_statistics(&params, &traj).unwrap();
        prop_assert!(rel_diff(&mat_vec(backward.a()), &mat_vec(reference.a())) < 1e-10);
        prop_assert!(rel_diff(backward.b(), reference.b()) < 1e-10);
    }

    /// The same for off-policy LSTD-Q(lambda) (section 2.4) against the forward sum.
    #[test]
    fn advantage_backward_equals_forward(
        seed in any::<u64>(), p in 1usize..4, m in 1usize..4, t in 1usize..40,
        gamma in 0.0f64..=1.0, lambda in 0.0f64..=1.0,
        terminal in any::<bool>(), literal in any::<bool>(),
    ) {
        let data = random_adv(seed, p, m, t);
        let params = LstdParams::new(gamma, lambda, 0.0).unwrap().with_restart(restart_of(literal));
        let traj = AdvantageTrajectory::new(p, &data.psi, m, &data.adv, &data.rewards, end_of(terminal))
            .with_rho(&data.rho)
            .with_start_weights(&data.g);
        let mut builder = StatisticsBuilder::new(p + m, params).unwrap();
        builder.add_advantage(&traj).unwrap();
        let backward = builder.finish();
        let reference = forward::advantage_statistics(&params, &traj).unwrap();
        prop_assert!(rel_diff(&mat_vec(backward.a()), &mat_vec(reference.a())) < 1e-10);
        prop_assert!(rel_diff(backward.b(), reference.b()) < 1e-10);
    }

    /// Statistics add across trajectories, and blocks spanning trajectory boundaries do not
    /// change them: many trajectories through one builder equal the sum of single ones.
    #[test]
    fn statistics_add_across_trajectories(seed in any::<u64>(), q in 1usize..5, k in 1usize..12) {
        let params = LstdParams::new(0.95, 0.7, 0.0).unwrap();
        let data: Vec<_> = (0..k).map(|i| random_q(seed.wrapping_add(i as u64), q, 50 + 37 * i)).collect();
        let mut together = StatisticsBuilder::new(q, params).unwrap();
        let mut sum = lstdq::Statistics::zeros(q).unwrap();
        for d in &data {
            let traj = QTrajectory::new(q, &d.features, &d.rewards, EpisodeEnd::Truncated).with_rho(&d.rho);
            together.add(&traj).unwrap();
            let mut single = StatisticsBuilder::new(q, params).unwrap();
            single.add(&traj).unwrap();
            sum.merge(&single.finish()).unwrap();
        }
        let together = together.finish();
        // The block size changes only the summation order.
        let mut tiny_blocks = StatisticsBuilder::new(q, params).unwrap().with_block_columns(7).unwrap();
        for d in &data {
            let traj = QTrajectory::new(q, &d.features, &d.rewards, EpisodeEnd::Truncated).with_rho(&d.rho);
            tiny_blocks.add(&traj).unwrap();
        }
        let tiny_blocks = tiny_blocks.finish();
        prop_assert!(rel_diff(&mat_vec(tiny_blocks.a()), &mat_vec(together.a())) < 1e-12);
        prop_assert!(rel_diff(tiny_blocks.b(), together.b()) < 1e-12);
        prop_assert_eq!(together.trajectories(), k);
        prop_assert!(rel_diff(&mat_vec(together.a()), &mat_vec(sum.a())) < 1e-12);
        prop_assert!(rel_diff(together.b(), sum.b()) < 1e-12);
    }
}

/// Appendix D: after thousands of sample-by-sample updates, the Sherman-Morrison weights equal
/// the direct LU solve of the same A + delta I to a relative 1e-8.
#[test]
fn sherman_morrison_equals_direct_solve() {
    for (q, seed) in [(3usize, 1u64), (8, 2), (16, 3)] {
        let params = LstdParams::new(0.9, 0.6, 1.0).unwrap();
        let mut recursive = RecursiveLstdq::new(q, params).unwrap();
        let mut builder = StatisticsBuilder::new(q, params).unwrap();
        for k in 0..20 {
            let d = random_q(seed * 100 + k, q, 250);
            let end = if k % 3 == 0 {
                EpisodeEnd::Terminal
            } else {
                EpisodeEnd::Truncated
            };
            let traj = QTrajectory::new(q, &d.features, &d.rewards, end)
                .with_rho(&d.rho)
                .with_start_weights(&d.g);
            recursive.add(&traj).unwrap();
            builder.add(&traj).unwrap();
        }
        assert_eq!(recursive.inverse().updates(), 5000);
        let direct = builder.finish().solve(params.delta()).unwrap();
        let w = recursive.weights().unwrap();
        let err = rel_diff(&w, &direct.w);
        assert!(err < 1e-8, "q = {q}: relative difference {err:e}");
    }
}

/// The drift of the recursive inverse after 150,000 updates (the paper's N for K = 50,
/// T = 3000), off-policy LSTD-Q(lambda) at q = 8 with the paper's gamma = lambda = 0.999,
/// non-negative state features (like normalised Gaussians) and sparse -1 rewards. Printed for
/// the record (`cargo test -- --nocapture`). Rounding in N updates of a matrix with condition
/// number kappa grows at most like N kappa eps; the assertion allows 1e-6 relative, far above
/// what was measured and far below a useful answer's error.
#[test]
fn sherman_morrison_drift_after_150000_updates() {
    use rand::Rng;
    let (p, m, t) = (4usize, 4usize, 3000usize);
    let params = LstdParams::new(0.999, 0.999, 1e-3).unwrap();
    let mut recursive = RecursiveLstdq::new(p + m, params).unwrap();
    let mut builder = StatisticsBuilder::new(p + m, params).unwrap();
    let mut r = common::rng(7_000);
    for _ in 0..50 {
        let psi: Vec<f64> = (0..(t + 1) * p).map(|_| r.random_range(0.0..1.0)).collect();
        let adv: Vec<f64> = (0..t * m).map(|_| r.random_range(-1.0..1.0)).collect();
        let rewards: Vec<f64> = (0..t)
            .map(|_| if r.random_bool(0.01) { -1.0 } else { 0.0 })
            .collect();
        let rho: Vec<f64> = (0..t).map(|_| r.random_range(0.95..1.05)).collect();
        let traj = AdvantageTrajectory::new(p, &psi, m, &adv, &rewards, EpisodeEnd::Truncated)
            .with_rho(&rho);
        recursive.add_advantage(&traj).unwrap();
        builder.add_advantage(&traj).unwrap();
    }
    assert_eq!(recursive.inverse().updates(), 150_000);
    let direct = builder.finish().solve(params.delta()).unwrap();
    let drift = rel_diff(&recursive.weights().unwrap(), &direct.w);
    println!(
        "Sherman-Morrison drift after 150000 updates (q = 8): {drift:e} (condition {:e})",
        direct.condition
    );
    assert!(drift < 1e-6, "drift {drift:e}");
}
