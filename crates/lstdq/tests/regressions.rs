//! Hand-computed cases, and regression tests for mistakes that peer libraries made.

mod common;

use common::{mat_vec, random_q, rel_diff};
use lstdq::{
    EpisodeEnd, LstdParams, QTrajectory, RecursiveInverse, RecursiveLstdq, StatisticsBuilder,
};

/// Tabular features and lambda = 0 on a deterministic two-state cycle: LSTDQ(0) solves the
/// empirical Bellman equations exactly, Q(s0) = 1 + gamma Q(s1), Q(s1) = gamma Q(s0), so
/// Q(s0) = 1 / (1 - gamma^2), Q(s1) = gamma / (1 - gamma^2).
#[test]
fn tabular_two_state_cycle_matches_bellman_solution() {
    let gamma = 0.9;
    let t = 101;
    let mut features = Vec::new();
    let mut rewards = Vec::new();
    for i in 0..=t {
        features.extend_from_slice(if i % 2 == 0 { &[1.0, 0.0] } else { &[0.0, 1.0] });
        if i < t {
            rewards.push(if i % 2 == 0 { 1.0 } else { 0.0 });
        }
    }
    let params = LstdParams::new(gamma, 0.0, 0.0).unwrap();
    let mut builder = StatisticsBuilder::new(2, params).unwrap();
    builder
        .add(&QTrajectory::new(
            2,
            &features,
            &rewards,
            EpisodeEnd::Truncated,
        ))
        .unwrap();
    let w = builder.finish().solve(0.0).unwrap().w;
    let expected = [1.0 / (1.0 - gamma * gamma), gamma / (1.0 - gamma * gamma)];
    assert!(rel_diff(&w, &expected) < 1e-12, "{w:?} vs {expected:?}");
}

/// A two-step trajectory computed by hand. With q = 1, phi = (1, 2, 3), rewards (1, 2),
/// rho = (1, 0.5, 2), gamma = 0.5, lambda = 1, g_0 = 1:
/// c_0 = 1, z_0 = 1; c_1 = 0.5, z_1 = 0.5 * 0.5 * 1 + 0.5 * 2 = 1.25;
/// d_0 = 1 - 0.5 * 0.5 * 2 = 0.5, d_1 = 2 - 0.5 * 2 * 3 = -1;
/// A = 1 * 0.5 + 1.25 * (-1) = -0.75, b = 1 * 1 + 1.25 * 2 = 3.5.
/// A trace accumulated in reverse time order (z_1 first) gives A = 2 * (-1) + ... instead.
#[test]
fn trace_runs_forward_in_time() {
    let params = LstdParams::new(0.5, 1.0, 0.0).unwrap();
    let features = [1.0, 2.0, 3.0];
    let rewards = [1.0, 2.0];
    let rho = [1.0, 0.5, 2.0];
    let mut builder = StatisticsBuilder::new(1, params).unwrap();
    builder
        .add(&QTrajectory::new(1, &features, &rewards, EpisodeEnd::Truncated).with_rho(&rho))
        .unwrap();
    let s = builder.finish();
    assert!(
        (s.a()[(0, 0)] - (-0.75)).abs() < 1e-15,
        "A = {}",
        s.a()[(0, 0)]
    );
    assert!((s.b()[0] - 3.5).abs() < 1e-15, "b = {}", s.b()[0]);
}

/// The same trajectory ending in a terminal state: phi_2 counts as 0, so d_1 = 2 and
/// A = 0.5 + 1.25 * 2 = 3.0.
#[test]
fn terminal_state_does_not_bootstrap() {
    let params = LstdParams::new(0.5, 1.0, 0.0).unwrap();
    let features = [1.0, 2.0, 3.0];
    let rewards = [1.0, 2.0];
    let rho = [1.0, 0.5];
    let mut builder = StatisticsBuilder::new(1, params).unwrap();
    builder
        .add(&QTrajectory::new(1, &features, &rewards, EpisodeEnd::Terminal).with_rho(&rho))
        .unwrap();
    let s = builder.finish();
    assert!((s.a()[(0, 0)] - 3.0).abs() < 1e-15, "A = {}", s.a()[(0, 0)]);
}

/// A symmetric Sherman-Morrison (taking y' B^-1 as (B^-1 y)') is wrong for the non-symmetric
/// B of LSTD. After updates with x != y the recursive inverse must equal the inverse of
/// delta I + sum x y' computed directly (here by Gauss-Jordan on a 2 x 2).
#[test]
fn sherman_morrison_is_the_general_rank_one_form() {
    let mut inv = RecursiveInverse::new(2, 1.0).unwrap();
    // B = I + x1 y1' + x2 y2' with x1 = (1, 0), y1 = (0, 2), x2 = (0, 1), y2 = (3, 0):
    // B = [[1, 2], [3, 1]], det = -5, B^-1 = [[-0.2, 0.4], [0.6, -0.2]].
    inv.rank_one_update(&[1.0, 0.0], &[0.0, 2.0]).unwrap();
    inv.rank_one_update(&[0.0, 1.0], &[3.0, 0.0]).unwrap();
    let expected = [-0.2, 0.6, 0.4, -0.2]; // column-major
    assert!(
        rel_diff(inv.inverse(), &expected) < 1e-14,
        "{:?}",
        inv.inverse()
    );
}

/// The regulariser delta I is added to a copy at solve time: solving twice gives the same w
/// and leaves A unchanged (a library that adds delta I in place lets it grow across solves).
#[test]
fn regulariser_is_not_added_in_place() {
    let params = LstdParams::new(0.9, 0.5, 0.5).unwrap();
    let d = random_q(11, 3, 200);
    let mut builder = StatisticsBuilder::new(3, params).unwrap();
    builder
        .add(&QTrajectory::new(3, &d.features, &d.rewards, EpisodeEnd::Truncated).with_rho(&d.rho))
        .unwrap();
    let stats = builder.finish();
    let a_before = mat_vec(stats.a());
    let first = stats.solve(0.5).unwrap();
    let second = stats.solve(0.5).unwrap();
    assert_eq!(first.w, second.w);
    assert_eq!(mat_vec(stats.a()), a_before);
}

/// After a terminal transition the recursive inverse keeps learning from the next
/// trajectories: it must equal the batch solve of all of them, not of the first alone.
#[test]
fn recursive_inverse_keeps_learning_after_a_terminal_transition() {
    let params = LstdParams::new(0.9, 0.5, 1e-3).unwrap();
    let first = random_q(21, 2, 30);
    let second = random_q(22, 2, 30);
    let mut recursive = RecursiveLstdq::new(2, params).unwrap();
    let mut builder = StatisticsBuilder::new(2, params).unwrap();
    let t1 = QTrajectory::new(2, &first.features, &first.rewards, EpisodeEnd::Terminal);
    let t2 = QTrajectory::new(2, &second.features, &second.rewards, EpisodeEnd::Truncated);
    for t in [&t1, &t2] {
        recursive.add(t).unwrap();
        builder.add(t).unwrap();
    }
    let w_all = builder.finish().solve(1e-3).unwrap().w;
    assert!(rel_diff(&recursive.weights().unwrap(), &w_all) < 1e-8);
    let mut only_first = StatisticsBuilder::new(2, params).unwrap();
    only_first.add(&t1).unwrap();
    let w_first = only_first.finish().solve(1e-3).unwrap().w;
    assert!(
        rel_diff(&w_first, &w_all) > 1e-2,
        "the second trajectory must matter"
    );
}

/// The builder keeps nothing between `finish` calls: two rounds over the same data give the
/// same statistics.
#[test]
fn finish_resets_the_builder() {
    let params = LstdParams::new(0.9, 0.5, 0.0).unwrap();
    let d = random_q(31, 4, 5000);
    let traj = QTrajectory::new(4, &d.features, &d.rewards, EpisodeEnd::Truncated);
    let mut builder = StatisticsBuilder::new(4, params).unwrap();
    builder.add(&traj).unwrap();
    let one = builder.finish();
    builder.add(&traj).unwrap();
    let two = builder.finish();
    assert_eq!(one, two);
}
