//! The episodic policy-gradient baselines (REINFORCE, GPOMDP, eNAC): their estimates against
//! closed forms on bandits and against a direct computation on a chain, eNAC against the
//! exact natural gradient of a random MDP, learning on a bandit and a continuous task, the
//! batch and record they keep, and their settings.

mod common;

use common::{Chain, FiniteMdp, NeverFails, solve};
use nac::{
    ConfigError, Environment, EpisodeRecord, GradientEstimator, Iteration, Learner,
    LearningConstants, LinearGaussian, LinearSoftmax, LstdError, OffNac, OffNacConfig, OnNac,
    OnNacConfig, Policy, PolicyGradient, PolicyGradientConfig, Step, StepInfo, StepSize,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const ESTIMATORS: [GradientEstimator; 3] = [
    GradientEstimator::Reinforce,
    GradientEstimator::Gpomdp,
    GradientEstimator::Enac,
];

/// A k-armed bandit as a one-step task: arm a pays `rewards[a]`; the observation is [1].
struct Bandit {
    rewards: Vec<f64>,
}

impl Environment for Bandit {
    type Observation = Vec<f64>;
    type Action = usize;
    type Error = NeverFails;

    fn start<R: Rng + ?Sized>(&mut self, _: &mut R) -> Result<Vec<f64>, NeverFails> {
        Ok(vec![1.0])
    }

    fn resume(&mut self) -> Option<Vec<f64>> {
        None
    }

    fn step<R: Rng + ?Sized>(
        &mut self,
        a: &usize,
        _: &mut R,
    ) -> Result<Step<Vec<f64>>, NeverFails> {
        Ok(Step {
            observation: vec![1.0],
            reward: self.rewards[*a],
            terminal: true,
            truncated: false,
            info: StepInfo::default(),
        })
    }
}

/// A one-step continuous task: the observation is [1], the action a in R pays -(a - 1)^2.
struct Quadratic;

/// The best action of [`Quadratic`].
const TARGET: f64 = 1.0;

impl Environment for Quadratic {
    type Observation = Vec<f64>;
    type Action = Vec<f64>;
    type Error = NeverFails;

    fn start<R: Rng + ?Sized>(&mut self, _: &mut R) -> Result<Vec<f64>, NeverFails> {
        Ok(vec![1.0])
    }

    fn resume(&mut self) -> Option<Vec<f64>> {
        None
    }

    fn step<R: Rng + ?Sized>(
        &mut self,
        a: &Vec<f64>,
        _: &mut R,
    ) -> Result<Step<Vec<f64>>, NeverFails> {
        Ok(Step {
            observation: vec![1.0],
            reward: -(a[0] - TARGET).powi(2),
            terminal: true,
            truncated: false,
            info: StepInfo::default(),
        })
    }
}

/// A walk on positions 0..=3 from 0, the goal 3 terminal: action 1 moves right, action 0
/// left (0 is a wall), either reversed with probability 0.2. A step pays -0.3, a bump into
/// the wall -1 and reaching the goal 2, so that the discounted rewards at a step t differ
/// between episodes (with a constant reward per step GPOMDP's optimal baseline would take
/// out everything but the episodes' lengths). Observations are one-hot over 0..=2.
struct Walk {
    position: usize,
}

impl Walk {
    fn observe(position: usize) -> Vec<f64> {
        let mut x = vec![0.0; 3];
        if position < 3 {
            x[position] = 1.0;
        }
        x
    }
}

impl Environment for Walk {
    type Observation = Vec<f64>;
    type Action = usize;
    type Error = NeverFails;

    fn start<R: Rng + ?Sized>(&mut self, _: &mut R) -> Result<Vec<f64>, NeverFails> {
        self.position = 0;
        Ok(Self::observe(0))
    }

    fn resume(&mut self) -> Option<Vec<f64>> {
        None
    }

    fn step<R: Rng + ?Sized>(
        &mut self,
        a: &usize,
        rng: &mut R,
    ) -> Result<Step<Vec<f64>>, NeverFails> {
        let right = (*a == 1) != (rng.random::<f64>() < 0.2);
        let (next, reward) = match (right, self.position) {
            (true, 2) => (3, 2.0),
            (true, p) => (p + 1, -0.3),
            (false, 0) => (0, -1.0),
            (false, p) => (p - 1, -0.3),
        };
        self.position = next;
        Ok(Step {
            observation: Self::observe(next),
            reward,
            terminal: next == 3,
            truncated: false,
            info: StepInfo::default(),
        })
    }
}

fn config(
    estimator: GradientEstimator,
    episodes_per_update: usize,
    baseline: bool,
    step_size: StepSize,
) -> PolicyGradientConfig {
    PolicyGradientConfig {
        constants: LearningConstants {
            step_size,
            gamma: 1.0,
            max_steps: 1,
            ..LearningConstants::default()
        },
        estimator,
        episodes_per_update,
        baseline,
        ..PolicyGradientConfig::default()
    }
}

fn logistic(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// Binomial(N, p) probabilities of 0..=N successes.
fn binomial(n: usize, p: f64) -> Vec<f64> {
    let mut choose = 1.0;
    (0..=n)
        .map(|k| {
            let pk = choose * p.powi(k as i32) * (1.0 - p).powi((n - k) as i32);
            choose = choose * (n - k) as f64 / (k + 1) as f64;
            pk
        })
        .collect()
}

/// The two-armed bandit with theta the logit of arm 0 against arm 1 (pi_0 = p = logistic
/// theta): grad log pi(0) = 1 - p, grad log pi(1) = -p, J = p r0 + (1 - p) r1, so
/// dJ/dtheta = p (1 - p) (r0 - r1); F = p (1 - p)^2 + (1 - p) p^2 = p (1 - p), and the
/// natural gradient F^{-1} dJ/dtheta = r0 - r1 whatever theta.
///
/// Per episode, REINFORCE without a baseline is X = G R, with Var X = p (1 - p)^2 r0^2 +
/// (1 - p) p^2 r1^2 - (dJ/dtheta)^2; the mean of B batch estimates of N episodes has the
/// standard error sqrt(Var X / (N B)). With the optimal baseline the estimate of a batch
/// depends only on the number n0 of arm-0 pulls: b = (n0 (1 - p)^2 r0 + n1 p^2 r1) /
/// (n0 (1 - p)^2 + n1 p^2), g = (n0 (1 - p) (r0 - b) - n1 p (r1 - b)) / N, so its exact
/// mean and variance are sums over n0 ~ Binomial(N, p). GPOMDP equals REINFORCE on one-step
/// episodes. Tolerance: 4 standard errors (exceeded with probability 6e-5 for a normal mean;
/// the seed is fixed, so the test is reproducible).
#[test]
fn reinforce_and_gpomdp_average_to_the_bandit_gradient() {
    let (r0, r1) = (0.2, 1.0);
    let theta0 = 0.5;
    let (n, batches) = (10, 2000);
    let p = logistic(theta0);
    let gradient = p * (1.0 - p) * (r0 - r1);
    let variance =
        p * (1.0 - p).powi(2) * r0 * r0 + (1.0 - p) * p * p * r1 * r1 - gradient * gradient;
    let plain_error = (variance / (n * batches) as f64).sqrt();
    // The optimal baseline's batch estimate, exactly.
    let with_baseline = |n0: usize| {
        let (c0, c1) = (n0 as f64, (n - n0) as f64);
        let (w0, w1) = (c0 * (1.0 - p).powi(2), c1 * p * p);
        let b = (w0 * r0 + w1 * r1) / (w0 + w1);
        (c0 * (1.0 - p) * (r0 - b) - c1 * p * (r1 - b)) / n as f64
    };
    let weights = binomial(n, p);
    let baseline_mean: f64 = (0..=n).map(|k| weights[k] * with_baseline(k)).sum();
    let baseline_variance: f64 = (0..=n)
        .map(|k| weights[k] * (with_baseline(k) - baseline_mean).powi(2))
        .sum();
    let baseline_error = (baseline_variance / batches as f64).sqrt();
    // The baseline lowers the variance a lot, at a bias of a few per cent at N = 10.
    assert!(baseline_variance < 0.2 * variance / n as f64);
    let bias = (baseline_mean - gradient) / gradient;
    assert!(
        bias.abs() > 1e-3 && bias.abs() < 0.15,
        "relative bias {bias}"
    );

    for estimator in [GradientEstimator::Reinforce, GradientEstimator::Gpomdp] {
        for baseline in [false, true] {
            let config = config(estimator, n, baseline, StepSize::Plain { alpha: 1.0 });
            let policy = LinearSoftmax::new(2, 1).unwrap();
            let mut learner =
                PolicyGradient::new(policy, vec![theta0], config.validate().unwrap()).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(17);
            let mut sum = 0.0;
            for _ in 0..batches * n {
                let record = learner.run_episode(
                    &mut Bandit {
                        rewards: vec![r0, r1],
                    },
                    &mut rng,
                );
                if let Some(eta) = record.unwrap().eta() {
                    sum += eta[0];
                    // Every batch is drawn at theta_0.
                    learner.set_theta(&[theta0]).unwrap();
                }
            }
            let mean = sum / batches as f64;
            let (expected, error) = if baseline {
                (baseline_mean, baseline_error)
            } else {
                (gradient, plain_error)
            };
            println!(
                "{estimator:?} baseline {baseline}: mean {mean:.5}, expected {expected:.5}, \
                 gradient {gradient:.5}, standard error {error:.1e}"
            );
            assert!(
                (mean - expected).abs() < 4.0 * error,
                "{estimator:?} baseline {baseline}: {mean} vs {expected} (se {error})"
            );
        }
    }
}

/// eNAC on bandits with deterministic rewards, where the compatible fit is exact: for the
/// softmax with the last arm as reference, phi~(a) = e_a - pi (e_{A-1} = 0), and
/// r(a) = phi~(a)' w + J holds for every arm with w_a = r(a) - r(A - 1), J = E[r]: the
/// natural gradient F^{-1} grad J is w (checked against F and grad J formed explicitly).
/// With the ridge r, w = (C + r I)^{-1} C w* with C the batch covariance of G, which the
/// test computes for two arms (C = q (1 - q), q the batch's share of arm 0) and bounds for
/// three (|w - w*| within 1e-4 at C's smallest eigenvalue near 0.1 and r = 1e-6).
#[test]
fn enac_on_a_bandit_is_the_natural_gradient() {
    let cases: [(usize, Vec<f64>, Vec<f64>); 2] = [
        (2, vec![0.5], vec![0.2, 1.0]),
        (3, vec![0.3, -0.4], vec![0.2, 1.0, -0.5]),
    ];
    for (arms, theta0, rewards) in cases {
        let policy = LinearSoftmax::new(arms, 1).unwrap();
        let m = arms - 1;
        // F and grad J from pi, and F^{-1} grad J.
        let mut fisher = vec![vec![0.0; m]; m];
        let mut gradient = vec![0.0; m];
        let mut phi = vec![0.0; m];
        for a in 0..arms {
            let pi = policy.log_probability(&theta0, &[1.0], &a).exp();
            policy.compatible_features(&theta0, &[1.0], &a, 0..m, &mut phi);
            for i in 0..m {
                gradient[i] += pi * phi[i] * rewards[a];
                for j in 0..m {
                    fisher[i][j] += pi * phi[i] * phi[j];
                }
            }
        }
        let natural = solve(&fisher, &gradient);
        for k in 0..m {
            assert!((natural[k] - (rewards[k] - rewards[m])).abs() < 1e-12);
        }

        let n = 2000;
        let config = config(
            GradientEstimator::Enac,
            n,
            true,
            StepSize::Plain { alpha: 1.0 },
        );
        let mut learner =
            PolicyGradient::new(policy, theta0.clone(), config.validate().unwrap()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut env = Bandit {
            rewards: rewards.clone(),
        };
        let records: Vec<EpisodeRecord> = (0..n)
            .map(|_| learner.run_episode(&mut env, &mut rng).unwrap())
            .collect();
        let w = records[n - 1].eta().unwrap();
        if arms == 2 {
            let q = learner
                .store()
                .iter()
                .filter(|t| t.actions()[0] == 0)
                .count() as f64
                / n as f64;
            let c = q * (1.0 - q);
            let shrunk = natural[0] * c / (c + 1e-6);
            assert!((w[0] - shrunk).abs() < 1e-9, "{} vs {shrunk}", w[0]);
        }
        for k in 0..m {
            assert!(
                (w[k] - natural[k]).abs() < 1e-4,
                "{arms} arms: {w:?} vs {natural:?}"
            );
        }
        // The system is well conditioned, and reported.
        let gradient = records[n - 1].last_gradient().unwrap();
        assert!(gradient.condition > 1.0 && gradient.condition < 1e3);
    }
}

/// On a random episodic MDP (gamma = 1, episodes of a few steps that end by termination)
/// eNAC's w from one batch of 40,000 episodes matches the exact natural gradient
/// F^{-1} grad J by dynamic programming, with F = E[sum_t phi~_t phi~_t'] the Fisher
/// information of the trajectory distribution (E[G G'], the cross terms vanishing): the
/// regression's population solution is Cov(G)^{-1} Cov(G, R) = F^{-1} grad J. The Monte-Carlo
/// error falls like 1/sqrt(N) (on-NAC's estimate in `natural_gradient.rs` measured 0.9 % at
/// this size); the tolerance of 5 % still fails the plain gradient, which is more than 30 %
/// away.
#[test]
fn enac_converges_to_the_exact_natural_gradient_of_an_mdp() {
    let mut mdp = FiniteMdp::random(2024, 4, 3, 2);
    let policy = LinearSoftmax::new(3, 3).unwrap();
    let theta = vec![0.3, -0.5, 0.8, -0.2, 0.6, 0.1];
    let (exact, plain, _) = mdp.exact_natural_gradient(&policy, &theta);
    let relative = |a: &[f64], b: &[f64]| {
        let d: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
        (d / b.iter().map(|y| y * y).sum::<f64>()).sqrt()
    };
    assert!(relative(&plain, &exact) > 0.3);
    let n = 40_000;
    let config = PolicyGradientConfig {
        constants: LearningConstants {
            gamma: 1.0,
            max_steps: 10_000,
            ..LearningConstants::default()
        },
        estimator: GradientEstimator::Enac,
        episodes_per_update: n,
        ..PolicyGradientConfig::default()
    };
    let mut learner = PolicyGradient::new(policy, theta, config.validate().unwrap()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut last = None;
    for _ in 0..n {
        let record = learner.run_episode(&mut mdp, &mut rng).unwrap();
        assert!(record.terminal);
        last = Some(record);
    }
    let w = last.unwrap().eta().unwrap().to_vec();
    let error = relative(&w, &exact);
    println!("eNAC w {w:?}\nexact {exact:?}\nrelative error {error:.4}");
    assert!(error < 0.05, "relative error {error}");
}

/// The phi~_{i,t} of every step of the batch at `theta`, episode by episode.
fn batch_features<P: Policy<Action = usize>>(
    learner: &PolicyGradient<P>,
    theta: &[f64],
) -> Vec<(Vec<Vec<f64>>, Vec<f64>)> {
    let policy = learner.policy();
    let n = policy.parameter_dim();
    learner
        .store()
        .iter()
        .map(|trajectory| {
            let features = (0..trajectory.len())
                .map(|t| {
                    let mut phi = vec![0.0; n];
                    policy.compatible_features(
                        theta,
                        trajectory.encoding(t),
                        &trajectory.actions()[t],
                        0..n,
                        &mut phi,
                    );
                    phi
                })
                .collect();
            (features, trajectory.rewards().to_vec())
        })
        .collect()
}

/// The three estimates written out as the equations state them, with plain loops over
/// nested vectors, for the batch `episodes` (features and rewards).
fn reference(
    estimator: GradientEstimator,
    baseline: bool,
    gamma: f64,
    ridge: f64,
    episodes: &[(Vec<Vec<f64>>, Vec<f64>)],
    n: usize,
) -> Vec<f64> {
    let count = episodes.len() as f64;
    let score = |features: &[Vec<f64>]| -> Vec<f64> {
        (0..n)
            .map(|k| features.iter().map(|phi| phi[k]).sum())
            .collect()
    };
    let ret = |rewards: &[f64]| -> f64 {
        rewards
            .iter()
            .enumerate()
            .map(|(t, r)| gamma.powi(t as i32) * r)
            .sum()
    };
    match estimator {
        GradientEstimator::Reinforce => (0..n)
            .map(|k| {
                let (mut num, mut den) = (0.0, 0.0);
                for (f, r) in episodes {
                    let g = score(f)[k];
                    num += g * g * ret(r);
                    den += g * g;
                }
                let b = if baseline && den > 0.0 {
                    num / den
                } else {
                    0.0
                };
                episodes
                    .iter()
                    .map(|(f, r)| score(f)[k] * (ret(r) - b))
                    .sum::<f64>()
                    / count
            })
            .collect(),
        GradientEstimator::Gpomdp => {
            let longest = episodes.iter().map(|(_, r)| r.len()).max().unwrap();
            // S_{i,t,k}, held at its last value after the episode ended (the absorbing
            // state's padding), and the reward gamma^t r_{t+1}, zero after the end.
            let running = |f: &[Vec<f64>], t: usize, k: usize| -> f64 {
                f[..=t.min(f.len() - 1)].iter().map(|phi| phi[k]).sum()
            };
            let reward =
                |r: &[f64], t: usize| -> f64 { r.get(t).map_or(0.0, |v| gamma.powi(t as i32) * v) };
            (0..n)
                .map(|k| {
                    let b: Vec<f64> = (0..longest)
                        .map(|t| {
                            let (mut num, mut den) = (0.0, 0.0);
                            for (f, r) in episodes.iter() {
                                let s = running(f, t, k);
                                num += s * s * reward(r, t);
                                den += s * s;
                            }
                            if baseline && den > 0.0 {
                                num / den
                            } else {
                                0.0
                            }
                        })
                        .collect();
                    episodes
                        .iter()
                        .map(|(f, r)| {
                            (0..longest)
                                .map(|t| running(f, t, k) * (reward(r, t) - b[t]))
                                .sum::<f64>()
                        })
                        .sum::<f64>()
                        / count
                })
                .collect()
        }
        GradientEstimator::Enac => {
            let q = n + usize::from(baseline);
            let rows: Vec<(Vec<f64>, f64)> = episodes
                .iter()
                .map(|(f, r)| {
                    let mut row = score(f);
                    if baseline {
                        row.push(1.0);
                    }
                    (row, ret(r))
                })
                .collect();
            // (Phi' Phi + N ridge D) [w; J] = Phi' R.
            let mut a = vec![vec![0.0; q]; q];
            let mut b = vec![0.0; q];
            for (row, r) in &rows {
                for i in 0..q {
                    b[i] += row[i] * r;
                    for j in 0..q {
                        a[i][j] += row[i] * row[j];
                    }
                }
            }
            for k in 0..n {
                a[k][k] += count * ridge;
            }
            solve(&a, &b)[..n].to_vec()
        }
    }
}

/// On the walk (random slips, episodes of 3 to 6 steps that end at the goal or at T = 6,
/// so that GPOMDP's baseline runs over fewer episodes at later steps), each estimate of two
/// successive batches equals the equations written out directly, to rounding; the record
/// carries g' F g with F the mean of phi~ phi~' over the batch's steps, N, the steps, and
/// eNAC's condition number (1 for the others).
#[test]
fn estimates_match_the_equations_on_a_walk() {
    let (n_batch, gamma, ridge) = (7, 0.9, 1e-3);
    for estimator in ESTIMATORS {
        for baseline in [false, true] {
            let config = PolicyGradientConfig {
                constants: LearningConstants {
                    step_size: StepSize::Plain { alpha: 0.3 },
                    gamma,
                    max_steps: 6,
                    ..LearningConstants::default()
                },
                estimator,
                episodes_per_update: n_batch,
                baseline,
                ridge,
            };
            let policy = LinearSoftmax::new(2, 3).unwrap();
            let mut learner =
                PolicyGradient::new(policy, vec![0.3, -0.2, 0.5], config.validate().unwrap())
                    .unwrap();
            let mut env = Walk { position: 0 };
            let mut rng = ChaCha8Rng::seed_from_u64(9);
            let (mut truncated, mut terminal) = (0, 0);
            for batch in 0..2 {
                let before = learner.theta().to_vec();
                for i in 0..n_batch {
                    let record = learner.run_episode(&mut env, &mut rng).unwrap();
                    if record.terminal {
                        terminal += 1;
                    } else {
                        truncated += 1;
                    }
                    assert_eq!(record.stored_trajectories, i + 1);
                    if i + 1 < n_batch {
                        assert!(record.iterations.is_empty());
                        assert_eq!(record.theta, before);
                        continue;
                    }
                    // The batch is the last N episodes, all new.
                    let episodes: Vec<usize> =
                        learner.store().iter().map(|t| t.episode()).collect();
                    let first = batch * n_batch;
                    assert_eq!(episodes, (first..first + n_batch).rev().collect::<Vec<_>>());
                    let features = batch_features(&learner, &before);
                    let expected = reference(estimator, baseline, gamma, ridge, &features, 3);
                    let [
                        Iteration::Stepped {
                            gradient,
                            step_factor,
                        },
                    ] = &record.iterations[..]
                    else {
                        panic!("one step: {:?}", record.iterations)
                    };
                    for k in 0..3 {
                        assert!(
                            (gradient.eta[k] - expected[k]).abs()
                                < 1e-12 * (1.0 + expected[k].abs()),
                            "{estimator:?} baseline {baseline}: {:?} vs {expected:?}",
                            gradient.eta
                        );
                    }
                    assert!(
                        expected.iter().any(|g| g.abs() > 1e-3),
                        "{estimator:?} baseline {baseline}: {expected:?}"
                    );
                    let steps: usize = features.iter().map(|(_, r)| r.len()).sum();
                    let quadratic = features
                        .iter()
                        .flat_map(|(f, _)| f)
                        .map(|phi| {
                            phi.iter()
                                .zip(&gradient.eta)
                                .map(|(a, b)| a * b)
                                .sum::<f64>()
                                .powi(2)
                        })
                        .sum::<f64>()
                        / steps as f64;
                    assert!((gradient.fisher_quadratic - quadratic).abs() < 1e-12 * quadratic);
                    assert_eq!(gradient.samples, steps as f64);
                    assert_eq!(gradient.effective_steps, steps as f64);
                    assert_eq!(gradient.effective_trajectories, n_batch as f64);
                    assert_eq!(gradient.block, 0..3);
                    assert_eq!(*step_factor, 0.3);
                    if estimator == GradientEstimator::Enac {
                        assert!(gradient.condition > 1.0);
                    } else {
                        assert_eq!(gradient.condition, 1.0);
                    }
                    for k in 0..3 {
                        assert_eq!(record.theta[k], before[k] + 0.3 * gradient.eta[k]);
                    }
                }
            }
            assert!(truncated > 0 && terminal > 0, "{truncated} {terminal}");
        }
    }
}

/// Every estimator learns the two-armed bandit (arm 1 pays 1, arm 0 nothing) from
/// theta_0 = 2 (pi(arm 0) = 0.88) with the plain and the Fisher-normalised step: after 30
/// updates of N = 10 episodes theta < -1, so pi(arm 1) > 0.73. From about theta = 2 the
/// plain REINFORCE step is alpha p (1 - p) ~ 0.2 and grows to 0.5 at theta = 0, the
/// Fisher-normalised one about alpha / sqrt(p (1 - p)) ~ 1.6: a handful of updates cross 0.
#[test]
fn every_estimator_learns_the_bandit() {
    let rules = [
        StepSize::Plain { alpha: 2.0 },
        StepSize::FisherNormalised {
            alpha: 0.5,
            damping: 0.0,
        },
    ];
    for estimator in ESTIMATORS {
        for step_size in rules {
            let config = config(estimator, 10, true, step_size);
            let policy = LinearSoftmax::new(2, 1).unwrap();
            let mut learner =
                PolicyGradient::new(policy, vec![2.0], config.validate().unwrap()).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(5);
            let mut env = Bandit {
                rewards: vec![0.0, 1.0],
            };
            for _ in 0..300 {
                learner.run_episode(&mut env, &mut rng).unwrap();
            }
            let theta = learner.theta()[0];
            println!("{estimator:?} {step_size:?}: theta {theta:.3}");
            assert!(theta < -1.0, "{estimator:?} {step_size:?}: theta {theta}");
        }
    }
}

/// A linear Gaussian policy (mean w, s.d. exp(s), from w = 0, s.d. 0.5) on the one-step task
/// rewarding -(a - 1)^2: every estimator moves the mean from 0 to within 0.25 of the best
/// action 1 in 40 updates of N = 10, with the plain and the Fisher-normalised step. (REINFORCE
/// and GPOMDP estimate grad J, whose mean component is 2 (1 - w); eNAC the natural gradient,
/// sigma^2 times smaller in that component, hence its larger plain alpha.)
#[test]
fn every_estimator_moves_a_gaussian_mean_toward_the_optimum() {
    for estimator in ESTIMATORS {
        let plain = if estimator == GradientEstimator::Enac {
            1.0
        } else {
            0.05
        };
        let rules = [
            StepSize::Plain { alpha: plain },
            StepSize::FisherNormalised {
                alpha: 0.3,
                damping: 0.0,
            },
        ];
        for step_size in rules {
            let config = config(estimator, 10, true, step_size);
            let policy = LinearGaussian::new(1, 1).unwrap();
            let theta0 = policy.initial_theta(0.5).unwrap();
            let mut learner =
                PolicyGradient::new(policy, theta0, config.validate().unwrap()).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(8);
            let mut last = None;
            for _ in 0..400 {
                last = Some(learner.run_episode(&mut Quadratic, &mut rng).unwrap());
            }
            let mean = learner.theta()[0];
            let sd = learner.theta()[1].exp();
            println!("{estimator:?} {step_size:?}: mean {mean:.3}, s.d. {sd:.3}");
            assert!(
                (mean - TARGET).abs() < 0.25,
                "{estimator:?} {step_size:?}: mean {mean}"
            );
            assert!(learner.theta().iter().all(|v| v.is_finite()));
            // A density has no saturation.
            let gradient = last.unwrap().last_gradient().cloned().unwrap();
            assert_eq!(gradient.saturated_share, 0.0);
        }
    }
}

fn validate(change: impl FnOnce(&mut PolicyGradientConfig)) -> Result<(), ConfigError> {
    let mut config = PolicyGradientConfig::default();
    change(&mut config);
    config.validate().map(|_| ())
}

#[test]
fn invalid_policy_gradient_configurations() {
    assert!(validate(|_| {}).is_ok());
    let defaults = PolicyGradientConfig::default();
    assert_eq!(
        (
            defaults.estimator,
            defaults.episodes_per_update,
            defaults.baseline,
            defaults.ridge
        ),
        (GradientEstimator::Enac, 10, true, 1e-6)
    );
    assert_eq!(
        validate(|c| c.episodes_per_update = 0),
        Err(ConfigError::ZeroEpisodesPerUpdate)
    );
    assert!(validate(|c| c.episodes_per_update = 1).is_ok());
    assert!(validate(|c| c.ridge = 0.0).is_ok());
    for ridge in [-1e-9, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        match validate(|c| c.ridge = ridge) {
            Err(ConfigError::InvalidRidge { ridge: found }) => {
                assert_eq!(found.to_bits(), ridge.to_bits())
            }
            other => panic!("ridge {ridge}: {other:?}"),
        }
    }
    for alpha in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        match validate(|c| c.constants.step_size = StepSize::Plain { alpha }) {
            Err(ConfigError::InvalidStepSize { alpha: found }) => {
                assert_eq!(found.to_bits(), alpha.to_bits())
            }
            other => panic!("alpha {alpha}: {other:?}"),
        }
    }
    assert_eq!(
        validate(|c| {
            c.constants.step_size = StepSize::FisherNormalised {
                alpha: 1.0,
                damping: -1.0,
            }
        }),
        Err(ConfigError::InvalidFisherDamping { damping: -1.0 })
    );
    assert_eq!(
        validate(|c| {
            c.constants.step_size = StepSize::Capped {
                alpha: 1.0,
                cap: 0.0,
                damping: 0.0,
            }
        }),
        Err(ConfigError::InvalidStepCap { cap: 0.0 })
    );
    assert_eq!(
        validate(|c| c.constants.max_steps = 0),
        Err(ConfigError::ZeroMaxSteps)
    );
    // gamma, the unused lambda and delta, and the condition limit are lstdq's to check.
    for (name, change) in [
        (
            "gamma",
            Box::new(|c: &mut PolicyGradientConfig| c.constants.gamma = 1.5)
                as Box<dyn Fn(&mut PolicyGradientConfig)>,
        ),
        (
            "lambda",
            Box::new(|c: &mut PolicyGradientConfig| c.constants.lambda = -0.1),
        ),
        (
            "delta",
            Box::new(|c: &mut PolicyGradientConfig| c.constants.delta = f64::NAN),
        ),
        (
            "max_condition",
            Box::new(|c: &mut PolicyGradientConfig| c.constants.max_condition = 1.0),
        ),
    ] {
        match validate(change) {
            Err(ConfigError::Critic(LstdError::InvalidParameter { name: found, .. })) => {
                assert!(found.contains(name), "{found} for {name}")
            }
            other => panic!("{name}: {other:?}"),
        }
    }
    // The errors name the value.
    let message = validate(|c| c.ridge = -2.5).unwrap_err().to_string();
    assert!(message.contains("-2.5"), "{message}");
}

/// Two runs from the same seed give the same theta to the bit and the same estimates; another
/// seed gives another theta.
#[test]
fn a_run_is_deterministic_for_a_seed() {
    let run = |estimator, seed| {
        let config = PolicyGradientConfig {
            constants: LearningConstants {
                step_size: StepSize::FisherNormalised {
                    alpha: 0.2,
                    damping: 1e-3,
                },
                gamma: 0.95,
                max_steps: 20,
                ..LearningConstants::default()
            },
            estimator,
            episodes_per_update: 5,
            ..PolicyGradientConfig::default()
        };
        let policy = LinearSoftmax::new(2, 5).unwrap();
        let mut learner =
            PolicyGradient::new(policy, vec![0.5; 5], config.validate().unwrap()).unwrap();
        let mut env = Chain::new(6, 0.1);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let etas: Vec<u64> = (0..40)
            .flat_map(|_| {
                let record = learner.run_episode(&mut env, &mut rng).unwrap();
                record
                    .eta()
                    .unwrap_or(&[])
                    .iter()
                    .map(|v| v.to_bits())
                    .collect::<Vec<_>>()
            })
            .collect();
        let theta: Vec<u64> = learner.theta().iter().map(|v| v.to_bits()).collect();
        (theta, etas)
    };
    for estimator in ESTIMATORS {
        let (theta, etas) = run(estimator, 4);
        assert_eq!(etas.len(), 8 * 5);
        assert_eq!(run(estimator, 4), (theta.clone(), etas));
        assert_ne!(run(estimator, 5).0, theta);
    }
}

/// eNAC without a ridge on one episode has the singular system [G; 1][G; 1]': the update is
/// held with lstdq's error and theta stays; rewards whose sums overflow f64 make a
/// REINFORCE or GPOMDP estimate infinite, which is held too (never a NaN in theta). The
/// learner goes on with the next batch.
#[test]
fn failed_estimates_hold_theta() {
    let singular = PolicyGradientConfig {
        ridge: 0.0,
        ..config(
            GradientEstimator::Enac,
            1,
            true,
            StepSize::Plain { alpha: 1.0 },
        )
    };
    let policy = LinearSoftmax::new(2, 1).unwrap();
    let mut learner = PolicyGradient::new(policy, vec![0.5], singular.validate().unwrap()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut env = Bandit {
        rewards: vec![0.0, 1.0],
    };
    for _ in 0..3 {
        let record = learner.run_episode(&mut env, &mut rng).unwrap();
        assert_eq!(record.held_iterations(), 1);
        let failure = record.iterations[0].failure().unwrap();
        assert!(
            matches!(
                failure.error,
                Some(LstdError::Singular { .. } | LstdError::IllConditioned { .. })
            ),
            "{failure:?}"
        );
        assert_eq!(record.iterations[0].block(), &(0..1));
        assert_eq!(learner.theta(), &[0.5]);
    }

    for estimator in [GradientEstimator::Reinforce, GradientEstimator::Gpomdp] {
        let config = config(estimator, 10, false, StepSize::Plain { alpha: 1.0 });
        let policy = LinearSoftmax::new(2, 1).unwrap();
        let mut learner =
            PolicyGradient::new(policy, vec![0.0], config.validate().unwrap()).unwrap();
        let mut huge = Bandit {
            rewards: vec![f64::MAX, -f64::MAX],
        };
        let records: Vec<EpisodeRecord> = (0..10)
            .map(|_| learner.run_episode(&mut huge, &mut rng).unwrap())
            .collect();
        let failure = records[9].iterations[0].failure().unwrap();
        assert_eq!(failure.error, Some(LstdError::NonFiniteStatistics));
        assert_eq!(learner.theta(), &[0.0]);
        // The next batch, of ordinary rewards, steps.
        for _ in 0..10 {
            learner.run_episode(&mut env, &mut rng).unwrap();
        }
        assert!(learner.theta()[0] < 0.0 && learner.theta()[0].is_finite());
    }
}

/// Setting a new theta between updates drops the episodes gathered under the old one;
/// setting the same theta keeps them.
#[test]
fn set_theta_starts_a_new_batch() {
    let config = config(
        GradientEstimator::Gpomdp,
        4,
        true,
        StepSize::Plain { alpha: 1.0 },
    );
    let policy = LinearSoftmax::new(2, 1).unwrap();
    let mut learner = PolicyGradient::new(policy, vec![0.0], config.validate().unwrap()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut env = Bandit {
        rewards: vec![0.0, 1.0],
    };
    for _ in 0..3 {
        learner.run_episode(&mut env, &mut rng).unwrap();
    }
    assert_eq!(learner.batch_len(), 3);
    learner.set_theta(&[0.0]).unwrap();
    assert_eq!(learner.batch_len(), 3);
    learner.set_theta(&[0.25]).unwrap();
    assert_eq!(learner.batch_len(), 0);
    assert!(learner.set_theta(&[f64::NAN]).is_err());
    assert_eq!(learner.theta(), &[0.25]);
    for i in 0..4 {
        let record = learner.run_episode(&mut env, &mut rng).unwrap();
        assert_eq!(record.iterations.len(), usize::from(i == 3));
    }
    assert_eq!(learner.batch_len(), 0);
    assert_eq!(learner.store().len(), 4);
    assert_eq!(learner.episode(), 7);
}

/// One driver written against [`Learner`] runs off-NAC, on-NAC and the episodic baselines.
fn drive<L>(learner: &mut L, env: &mut Bandit, episodes: usize) -> Vec<EpisodeRecord>
where
    L: Learner,
    L::Policy: Policy<Observation = Vec<f64>, Action = usize>,
{
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    (0..episodes)
        .map(|_| learner.run_episode(env, &mut rng).unwrap())
        .collect()
}

#[test]
fn one_driver_runs_every_learner() {
    let constants = LearningConstants {
        step_size: StepSize::Plain { alpha: 0.5 },
        gamma: 1.0,
        max_steps: 1,
        ..LearningConstants::default()
    };
    let policy = LinearSoftmax::new(2, 1).unwrap();
    let mut env = Bandit {
        rewards: vec![0.0, 1.0],
    };
    let off = OffNacConfig {
        constants: constants.clone(),
        ..OffNacConfig::default()
    };
    let on = OnNacConfig {
        constants: constants.clone(),
        ..OnNacConfig::default()
    };
    let episodic = PolicyGradientConfig {
        constants,
        episodes_per_update: 5,
        ..PolicyGradientConfig::default()
    };
    let mut off = OffNac::new(policy, vec![1.0], off.validate().unwrap()).unwrap();
    let mut on = OnNac::new(policy, vec![1.0], on.validate().unwrap()).unwrap();
    let mut episodic =
        PolicyGradient::new(policy, vec![1.0], episodic.validate().unwrap()).unwrap();
    assert_eq!(drive(&mut off, &mut env, 20).len(), 20);
    assert_eq!(drive(&mut on, &mut env, 20).len(), 20);
    let records = drive(&mut episodic, &mut env, 20);
    let updates = records.iter().filter(|r| !r.iterations.is_empty()).count();
    assert_eq!(updates, 4);
    assert!(
        records
            .iter()
            .all(|r| r.sigma == 0.0 && r.behaviour_theta.len() == 1)
    );
    assert!(episodic.theta()[0] < 1.0);
    assert_eq!(episodic.constants().max_steps, 1);
}

/// A task whose length depends on the first action: from the start, action 0 ends the
/// episode and action 1 leads to a second step, which ends it whatever the action; every
/// step pays 1, the observation is always [1].
struct LongerIfRight {
    steps: usize,
}

impl Environment for LongerIfRight {
    type Observation = Vec<f64>;
    type Action = usize;
    type Error = NeverFails;

    fn start<R: Rng + ?Sized>(&mut self, _: &mut R) -> Result<Vec<f64>, NeverFails> {
        self.steps = 0;
        Ok(vec![1.0])
    }

    fn resume(&mut self) -> Option<Vec<f64>> {
        None
    }

    fn step<R: Rng + ?Sized>(
        &mut self,
        a: &usize,
        _: &mut R,
    ) -> Result<Step<Vec<f64>>, NeverFails> {
        self.steps += 1;
        Ok(Step {
            observation: vec![1.0],
            reward: 1.0,
            terminal: self.steps == 2 || *a == 0,
            truncated: false,
            info: StepInfo::default(),
        })
    }
}

/// GPOMDP's time-dependent baseline where the episodes' lengths depend on the actions. With
/// pi_0 = p = logistic theta, J = 1 + (1 - p) and dJ/dtheta = -p (1 - p). Averaged over the
/// episodes still running at t, the baseline would equal every running episode's reward (all
/// pay 1), so each batch's estimate would be exactly 0; averaged over every episode, an
/// ended one held at its last score sum with reward 0 (the padding), it keeps the gradient,
/// up to the optimal baseline's bias of order 1/N.
///
/// Tolerance: the mean of B = 2000 batch estimates (N = 20) within 4 of their empirical
/// standard errors plus 10 % of |dJ/dtheta| for that bias (measured: 7.8 % at N = 20, 1.7 %
/// at N = 80, so shrinking as 1/N), and without the
/// baseline (unbiased) within 4 standard errors. Fixed seed.
#[test]
fn gpomdp_keeps_the_gradient_when_the_length_depends_on_the_actions() {
    let theta0 = 0.3;
    let (n, batches) = (20, 2000);
    let p = logistic(theta0);
    let gradient = -p * (1.0 - p);
    for baseline in [true, false] {
        let mut settings = config(
            GradientEstimator::Gpomdp,
            n,
            baseline,
            StepSize::Plain { alpha: 1.0 },
        );
        settings.constants.max_steps = 2;
        let policy = LinearSoftmax::new(2, 1).unwrap();
        let mut learner =
            PolicyGradient::new(policy, vec![theta0], settings.validate().unwrap()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let mut estimates = Vec::with_capacity(batches);
        while estimates.len() < batches {
            let record = learner
                .run_episode(&mut LongerIfRight { steps: 0 }, &mut rng)
                .unwrap();
            if let Some(eta) = record.eta() {
                estimates.push(eta[0]);
                learner.set_theta(&[theta0]).unwrap();
            }
        }
        let mean = estimates.iter().sum::<f64>() / batches as f64;
        let variance =
            estimates.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (batches - 1) as f64;
        let error = (variance / batches as f64).sqrt();
        let allowance = if baseline { 0.1 * gradient.abs() } else { 0.0 };
        println!("baseline {baseline}: mean {mean:.5}, gradient {gradient:.5}, se {error:.1e}");
        assert!(
            (mean - gradient).abs() < 4.0 * error + allowance,
            "baseline {baseline}: {mean} against {gradient} (se {error})"
        );
    }
}
