//! The actor and the critic agree: the natural gradient that `nac`'s off-NAC computes for the
//! CPG policies of `hier-policy` (Algorithm 2, lines 14-30) equals the solution of `lstdq`'s
//! off-policy LSTD-Q(lambda) built here, step by step, from the same recorded trajectories.
//!
//! The two paths share only the policy's definition and lstdq's builder. nac stores encodings
//! and log b, recomputes rho and the compatible features in batches over whole trajectories
//! (the tree overrides the batch with its two-pass form), keeps the last K trajectories, sets
//! the start weights by its rule, zeroes psi(s_T) after a terminal step and splits the
//! solution into v and eta. The direct path here evaluates the per-step methods of the policy
//! (`log_probability` for pi and b, `compatible_features` for the features, `value_features`
//! for psi), writes the start weights from their definition and hands everything to lstdq.
//! A mistake on either side in the block's coordinates, the selection of the stored
//! trajectories, rho, g or the terminal convention moves eta far outside the tolerance
//! (each of these was checked by breaking the direct path on purpose).
//!
//! Tolerance: the two paths sum the same numbers in different orders, so the statistics agree
//! to a few ulps per term and the solutions to about that times the condition number of
//! A + delta I (delta is drawn from 1e-4 to 10; cases above 1e8 are skipped). Each case allows
//! 1e-14 x condition + 1e-12, relative to the largest entry; the largest error seen over the
//! fixed seeds was about 1e-17 x condition. Seeds are fixed (the proptest seed and each
//! case's data seed), so the test is reproducible.

use hier_policy::{CpgObservation, FlatCpgPolicy, HierarchicalCpgPolicy};
use lstdq::{AdvantageTrajectory, EpisodeEnd, LstdParams, SolveOptions, StatisticsBuilder};
use nac::{
    Learner, LearningConstants, OffNac, OffNacConfig, Policy, RecordedTrajectory, StartWeights,
    StepInfo, Trajectory,
};
use off_nac_tests::{rel_diff, seeded_config};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;
use std::ops::Range;

/// The critic's constants of one case.
#[derive(Debug, Clone, Copy)]
struct Constants {
    capacity: usize,
    gamma: f64,
    lambda: f64,
    delta: f64,
    /// `None`: g_0 = 1. `Some(w)`: g_t = 1/z on the w + 1 steps up to the last collision.
    window: Option<usize>,
}

/// One recorded trajectory: the observations s_0 .. s_T, the behaviour parameters, the
/// actions, rewards and collision events, and how it ended.
#[derive(Debug, Clone)]
struct Recorded {
    observations: Vec<CpgObservation>,
    behaviour_theta: Vec<f64>,
    actions: Vec<usize>,
    rewards: Vec<f64>,
    collisions: Vec<bool>,
    end: EpisodeEnd,
}

/// `count` trajectories of 1 to 25 steps, each under its own behaviour parameters
/// Xi = theta + U[-spread, spread]^n, with actions drawn from b = pi_Xi.
fn record<P: Policy<Observation = CpgObservation, Action = usize>>(
    policy: &P,
    theta: &[f64],
    spread: f64,
    count: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<Recorded> {
    let mut encoding = vec![0.0; policy.encoding_dim()];
    (0..count)
        .map(|_| {
            let t_len = rng.random_range(1..=25);
            let behaviour_theta: Vec<f64> = theta
                .iter()
                .map(|x| x + rng.random_range(-spread..=spread))
                .collect();
            let observations: Vec<CpgObservation> = (0..=t_len)
                .map(|_| CpgObservation {
                    lambda: rng.random_range(0.0..TAU),
                    d: rng.random_range(0.0..1.5),
                    nu: rng.random_range(0.0..TAU),
                })
                .collect();
            let actions = observations[..t_len]
                .iter()
                .map(|o| {
                    policy.encode(o, &mut encoding);
                    policy.sample(&behaviour_theta, &encoding, rng)
                })
                .collect();
            Recorded {
                observations,
                behaviour_theta,
                actions,
                rewards: (0..t_len).map(|_| rng.random_range(-1.0..1.0)).collect(),
                collisions: (0..t_len).map(|_| rng.random_bool(0.15)).collect(),
                end: if rng.random_bool(0.5) {
                    EpisodeEnd::Terminal
                } else {
                    EpisodeEnd::Truncated
                },
            }
        })
        .collect()
}

/// What nac computes: every trajectory stored through `Trajectory::from_recorded` and
/// `OffNac::push_trajectory`, then `OffNac::natural_gradient(block)`. `Ok((v, eta,
/// condition))`, or `Err` when the critic refused to solve.
fn through_nac<P: Policy<Observation = CpgObservation, Action = usize>>(
    policy: P,
    theta: &[f64],
    block: Range<usize>,
    constants: Constants,
    data: &[Recorded],
) -> Result<(Vec<f64>, Vec<f64>, f64), nac::NacError> {
    let config = OffNacConfig {
        constants: LearningConstants {
            gamma: constants.gamma,
            lambda: constants.lambda,
            delta: constants.delta,
            ..LearningConstants::default()
        },
        capacity: constants.capacity,
        start_weights: match constants.window {
            None => StartWeights::InitialState,
            Some(window) => StartWeights::CollisionWindow { window },
        },
        ..OffNacConfig::default()
    }
    .validate()
    .unwrap();
    let mut learner = OffNac::new(policy, theta.to_vec(), config).unwrap();
    for (k, d) in data.iter().enumerate() {
        let policy = learner.policy();
        let (e, p) = (policy.encoding_dim(), policy.value_dim());
        let mut encodings = vec![0.0; d.actions.len() * e];
        let mut value_features = vec![0.0; d.observations.len() * p];
        for (t, o) in d.observations.iter().enumerate() {
            if t < d.actions.len() {
                policy.encode(o, &mut encodings[t * e..(t + 1) * e]);
            }
            policy.value_features(o, &mut value_features[t * p..(t + 1) * p]);
        }
        let info: Vec<StepInfo> = d
            .collisions
            .iter()
            .map(|&collision| StepInfo {
                collision,
                success: false,
            })
            .collect();
        let trajectory = Trajectory::from_recorded(
            &RecordedTrajectory {
                episode: k,
                behaviour_theta: &d.behaviour_theta,
                sigma: 0.0,
                encodings: &encodings,
                actions: &d.actions,
                behaviour_log_probabilities: None,
                value_features: &value_features,
                rewards: &d.rewards,
                info: Some(&info),
                end: d.end,
            },
            policy,
        )
        .unwrap();
        learner.push_trajectory(trajectory).unwrap();
    }
    let g = learner.natural_gradient(block)?;
    Ok((g.value_weights, g.eta, g.condition))
}

/// Start weights from their definition: g_0 = 1, or with a collision window w, g_t = 1/z for
/// max(0, t_c - w) <= t <= t_c, where t_c is the last step whose action collided and z the
/// number of those steps (g_0 = 1 when nothing collided).
fn start_weights(collisions: &[bool], window: Option<usize>) -> Vec<f64> {
    let mut g = vec![0.0; collisions.len()];
    match window.and_then(|w| collisions.iter().rposition(|&c| c).map(|t_c| (w, t_c))) {
        Some((w, t_c)) => {
            let first = t_c.saturating_sub(w);
            let z = (t_c - first + 1) as f64;
            g[first..=t_c].fill(1.0 / z);
        }
        None => g[0] = 1.0,
    }
    g
}

/// What the critic computes from the same data, step by step: only the last K trajectories,
/// rho_t = pi_theta(a_t | s_t) / b(a_t | s_t), the compatible features of `block`, psi(s_T) = 0
/// after a terminal step, then (A + delta I)^-1 b split into v and eta.
fn direct<P: Policy<Observation = CpgObservation, Action = usize>>(
    policy: &P,
    theta: &[f64],
    block: Range<usize>,
    constants: Constants,
    data: &[Recorded],
) -> Result<(Vec<f64>, Vec<f64>), lstdq::LstdError> {
    let (p, m) = (policy.value_dim(), block.len());
    let params = LstdParams::new(constants.gamma, constants.lambda, constants.delta)?;
    let mut builder = StatisticsBuilder::new(p + m, params).unwrap();
    let mut encoding = vec![0.0; policy.encoding_dim()];
    let kept = data.len().min(constants.capacity);
    for d in &data[data.len() - kept..] {
        let t_len = d.actions.len();
        let mut psi = vec![0.0; (t_len + 1) * p];
        let mut features = vec![0.0; t_len * m];
        let mut rho = vec![0.0; t_len];
        for (t, o) in d.observations.iter().enumerate() {
            if t == t_len && d.end == EpisodeEnd::Terminal {
                break;
            }
            policy.value_features(o, &mut psi[t * p..(t + 1) * p]);
            if t < t_len {
                policy.encode(o, &mut encoding);
                let a = d.actions[t];
                policy.compatible_features(
                    theta,
                    &encoding,
                    &a,
                    block.clone(),
                    &mut features[t * m..(t + 1) * m],
                );
                let log_pi = policy.log_probability(theta, &encoding, &a);
                let log_b = policy.log_probability(&d.behaviour_theta, &encoding, &a);
                rho[t] = (log_pi - log_b).exp();
            }
        }
        let g = start_weights(&d.collisions, constants.window);
        let view = AdvantageTrajectory::new(p, &psi, m, &features, &d.rewards, d.end)
            .with_rho(&rho)
            .with_start_weights(&g);
        builder.add_advantage(&view)?;
    }
    let solution = builder
        .finish()
        .solve_with(&SolveOptions::new(constants.delta)?)?;
    let (v, eta) = solution.w.split_at(p);
    Ok((v.to_vec(), eta.to_vec()))
}

fn agree<P: Policy<Observation = CpgObservation, Action = usize> + Clone>(
    policy: P,
    theta: &[f64],
    block: Range<usize>,
    constants: Constants,
    data: &[Recorded],
) -> Result<(), TestCaseError> {
    let from_nac = through_nac(policy.clone(), theta, block.clone(), constants, data);
    let from_critic = direct(&policy, theta, block, constants, data);
    match (from_nac, from_critic) {
        (Ok((v, eta, condition)), Ok((v_direct, eta_direct))) => {
            prop_assume!(condition < 1e8);
            let tol = 1e-14 * condition + 1e-12;
            let (dv, deta) = (rel_diff(&v, &v_direct), rel_diff(&eta, &eta_direct));
            prop_assert!(deta < tol, "eta differs by {deta:e} (tolerance {tol:e})");
            prop_assert!(dv < tol, "v differs by {dv:e} (tolerance {tol:e})");
        }
        (Err(_), Err(_)) => {}
        (a, b) => prop_assert!(false, "one path failed: nac {a:?}, direct {b:?}"),
    }
    Ok(())
}

fn constants_strategy() -> impl Strategy<Value = Constants> {
    (
        1usize..=6,
        0.0f64..=1.0,
        0.0f64..=1.0,
        -4.0f64..=1.0,
        prop_oneof![Just(None), (0usize..=6).prop_map(Some)],
    )
        .prop_map(|(capacity, gamma, lambda, log_delta, window)| Constants {
            capacity,
            gamma,
            lambda,
            delta: 10f64.powf(log_delta),
            window,
        })
}

proptest! {
    #![proptest_config(seeded_config(32, 0x5eed_0003))]

    /// The flat CPG policy of eq. 28-30 (four parameters), any block of coordinates, one to
    /// eight stored trajectories against a capacity of one to six.
    #[test]
    fn flat_policy_natural_gradient_is_the_critic_solution(
        seed in any::<u64>(),
        constants in constants_strategy(),
        count in 1usize..=8,
        block in (0usize..4).prop_flat_map(|start| (Just(start), start + 1..=4)),
    ) {
        let policy = FlatCpgPolicy::four();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let theta: Vec<f64> = (0..4).map(|_| rng.random_range(-40.0..=40.0)).collect();
        let data = record(&policy, &theta, 2.0, count, &mut rng);
        agree(policy, &theta, block.0..block.1, constants, &data)?;
    }
}

proptest! {
    #![proptest_config(seeded_config(16, 0x5eed_0004))]

    /// The hierarchical CPG policy of eq. 31-32 (62 parameters), one tree layer as the block
    /// (section 3.2: the critic sees only the layer's compatible features).
    #[test]
    fn tree_layer_natural_gradient_is_the_critic_solution(
        seed in any::<u64>(),
        constants in constants_strategy(),
        count in 1usize..=5,
        layer in 1usize..=5,
    ) {
        let policy = HierarchicalCpgPolicy::new();
        let block = policy.tree().layer_range(layer);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let theta: Vec<f64> = (0..policy.parameter_dim())
            .map(|_| rng.random_range(-3.0..=3.0))
            .collect();
        let data = record(&policy, &theta, 0.3, count, &mut rng);
        agree(policy, &theta, block, constants, &data)?;
    }
}
