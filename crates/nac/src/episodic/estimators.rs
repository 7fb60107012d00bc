//! The three Monte-Carlo estimates of a batch (REINFORCE, GPOMDP, eNAC), over buffers that
//! are reused from one update to the next.

use std::time::Instant;

use lstdq::{LstdError, MatRef, SolveOptions, Statistics};

use crate::estimate::fisher_quadratic;
use crate::norm::euclidean_norm;
use crate::record::saturated_log_probability;
use crate::{
    Action, CriticFailure, GradientEstimator, NaturalGradient, Policy, PolicyGradientConfig,
    TrajectoryStore,
};

/// The buffers of the estimates. Each grows to the largest batch it has met and is then
/// reused, so that an update allocates nothing but the estimate it returns and, for eNAC,
/// lstdq's solve of a (n + 1) x (n + 1) system.
#[derive(Debug, Clone, Default)]
pub(super) struct Workspace {
    /// phi~_{i,t} row by row, episode after episode (sum_i T_i x n).
    features: Vec<f64>,
    /// log pi_theta(a_t | s_t) of the same steps.
    log_pi: Vec<f64>,
    /// One per step: the weights of the unweighted Fisher average.
    ones: Vec<f64>,
    /// G_i row by row (N x n).
    scores: Vec<f64>,
    /// R_i (N).
    returns: Vec<f64>,
    /// The baseline's numerators, then the baseline itself: b_k (n) or b_{t,k} (T_max x n).
    baseline: Vec<f64>,
    /// The baseline's denominators sum_i G_ik^2 or sum_i S_{i,t,k}^2.
    denominators: Vec<f64>,
    /// S_{i,t}, the running score of the episode at hand (n).
    running: Vec<f64>,
    /// The estimate g (n).
    direction: Vec<f64>,
    /// eNAC's normal matrix (1/N) Phi' Phi + r D, column-major (q x q).
    normal: Vec<f64>,
    /// eNAC's right-hand side (1/N) Phi' R (q).
    rhs: Vec<f64>,
}

impl Workspace {
    /// The estimate of `settings.estimator` over every trajectory of `batch`, at `theta`. A
    /// failed eNAC solve is lstdq's error; an estimate with a non-finite coordinate is
    /// [`LstdError::NonFiniteStatistics`] (its sums overflowed f64).
    pub(super) fn estimate<P: Policy>(
        &mut self,
        policy: &P,
        theta: &[f64],
        batch: &TrajectoryStore<P::Action>,
        settings: &PolicyGradientConfig,
        solve: &SolveOptions,
    ) -> Result<NaturalGradient, CriticFailure> {
        let n = policy.parameter_dim();
        let episodes = batch.len();
        let total: usize = batch.iter().map(|t| t.len()).sum();

        // grad log pi at the current theta for every step of the batch.
        let clock = Instant::now();
        self.features.resize(total * n, 0.0);
        self.log_pi.resize(total, 0.0);
        let mut offset = 0;
        for trajectory in batch.iter() {
            let t_len = trajectory.len();
            policy.compatible_features_batch(
                theta,
                trajectory.encodings(),
                trajectory.actions(),
                0..n,
                &mut self.features[offset * n..(offset + t_len) * n],
                &mut self.log_pi[offset..offset + t_len],
            );
            offset += t_len;
        }
        // A density has no saturation in this sense; only probabilities count.
        let saturated = if <P::Action as Action>::DISCRETE {
            self.log_pi[..total]
                .iter()
                .filter(|&&lp| saturated_log_probability(lp))
                .count()
        } else {
            0
        };
        let recompute_time = clock.elapsed();

        let clock = Instant::now();
        self.direction.clear();
        self.direction.resize(n, 0.0);
        let gamma = settings.constants.gamma;
        let condition = match settings.estimator {
            GradientEstimator::Reinforce => {
                self.episode_sums(batch, n, gamma);
                self.reinforce(episodes, n, settings.baseline);
                1.0
            }
            GradientEstimator::Gpomdp => {
                self.gpomdp(batch, n, gamma, settings.baseline);
                1.0
            }
            GradientEstimator::Enac => {
                self.episode_sums(batch, n, gamma);
                self.enac(episodes, n, settings.baseline, settings.ridge, solve)?
            }
        };
        let critic_time = clock.elapsed();
        let eta = &self.direction[..n];
        if eta.iter().any(|g| !g.is_finite()) {
            return Err(LstdError::NonFiniteStatistics.into());
        }

        // On-policy: F is the plain average of phi~ phi~' over the batch's steps.
        self.ones.resize(total, 1.0);
        let fisher_quadratic =
            fisher_quadratic(&self.features[..total * n], &self.ones, eta, total as f64);
        Ok(NaturalGradient {
            block: 0..n,
            eta: eta.to_vec(),
            // There is no critic on psi(s): eNAC's offset J is a constant, not value weights.
            value_weights: Vec::new(),
            condition,
            eta_norm: euclidean_norm(eta),
            fisher_quadratic,
            samples: total as f64,
            saturated_share: if total > 0 {
                saturated as f64 / total as f64
            } else {
                0.0
            },
            // On-policy: every importance weight is one.
            effective_trajectories: episodes as f64,
            effective_steps: total as f64,
            recompute_time,
            critic_time,
        })
    }

    /// G_i = sum_t phi~_{i,t} into `scores` and R_i = sum_t gamma^t r^i_{t+1} into `returns`.
    fn episode_sums<A: Action>(&mut self, batch: &TrajectoryStore<A>, n: usize, gamma: f64) {
        let episodes = batch.len();
        self.scores.clear();
        self.scores.resize(episodes * n, 0.0);
        self.returns.clear();
        self.returns.resize(episodes, 0.0);
        let mut offset = 0;
        for (i, trajectory) in batch.iter().enumerate() {
            let t_len = trajectory.len();
            let score = &mut self.scores[i * n..(i + 1) * n];
            for phi in self.features[offset * n..(offset + t_len) * n].chunks_exact(n) {
                for (s, f) in score.iter_mut().zip(phi) {
                    *s += f;
                }
            }
            self.returns[i] = discounted_return(trajectory.rewards(), gamma);
            offset += t_len;
        }
    }

    /// REINFORCE: g_k = (1/N) sum_i G_ik (R_i - b_k), with
    /// b_k = sum_i G_ik^2 R_i / sum_i G_ik^2 (0 where the denominator is 0) or b = 0.
    fn reinforce(&mut self, episodes: usize, n: usize, baseline: bool) {
        self.baseline.clear();
        self.baseline.resize(n, 0.0);
        if baseline {
            self.denominators.clear();
            self.denominators.resize(n, 0.0);
            for (score, &r) in self.scores.chunks_exact(n).zip(&self.returns) {
                for k in 0..n {
                    let square = score[k] * score[k];
                    self.baseline[k] += square * r;
                    self.denominators[k] += square;
                }
            }
            optimal_baseline(&mut self.baseline, &self.denominators);
        }
        for (score, &r) in self.scores.chunks_exact(n).zip(&self.returns) {
            for k in 0..n {
                self.direction[k] += score[k] * (r - self.baseline[k]);
            }
        }
        scale(&mut self.direction, episodes);
    }

    /// GPOMDP: g_k = (1/N) sum_i sum_t S_{i,t,k} (gamma^t r^i_{t+1} - b_{t,k}), with
    /// b_{t,k} = sum_i S_{i,t,k}^2 gamma^t r^i_{t+1} / sum_i S_{i,t,k}^2 over every episode,
    /// an ended one held at its last S with reward 0 up to the longest episode's length
    /// (0 where the denominator is 0), or b = 0. Two passes over the
    /// features: the baseline first, then the estimate, so that g is not the difference of
    /// two large sums.
    fn gpomdp<A: Action>(
        &mut self,
        batch: &TrajectoryStore<A>,
        n: usize,
        gamma: f64,
        baseline: bool,
    ) {
        let longest = batch.iter().map(|t| t.len()).max().unwrap_or(0);
        self.baseline.clear();
        self.baseline.resize(longest * n, 0.0);
        if baseline {
            self.denominators.clear();
            self.denominators.resize(longest * n, 0.0);
            self.running_sums(batch, n, gamma, |t, s, reward, numerators, denominators| {
                for k in 0..n {
                    let square = s[k] * s[k];
                    numerators[t * n + k] += square * reward;
                    denominators[t * n + k] += square;
                }
            });
            optimal_baseline(&mut self.baseline, &self.denominators);
        }
        let mut direction = std::mem::take(&mut self.direction);
        self.running_sums(batch, n, gamma, |t, s, reward, baseline, _| {
            for k in 0..n {
                direction[k] += s[k] * (reward - baseline[t * n + k]);
            }
        });
        scale(&mut direction, batch.len());
        self.direction = direction;
    }

    /// Calls `visit(t, S_{i,t}, gamma^t r^i_{t+1}, baseline, denominators)` for every step of
    /// every episode of the batch, in order, and for the steps t from an episode's end to the
    /// longest episode's, with its last S and a reward of zero.
    ///
    /// The padding is what keeps the time-dependent baseline unbiased when episodes differ in
    /// length: an ended episode sits in an absorbing state with no reward and no more actions,
    /// so its S stays where it stopped, and E[S_{i,t}] = 0 holds for every t over all episodes
    /// (a stopped sum of zero-mean scores), so E[sum_t S_{i,t} b_t] = 0. Summing the baseline
    /// over the episodes that reach step t only would not be: whether an episode reaches t
    /// depends on its earlier actions, whose scores are in S_{i,t}. (On CartPole, where every
    /// step pays 1, that form sets gamma^t r - b_t to zero for every surviving episode and
    /// learns to fail.)
    fn running_sums<A: Action>(
        &mut self,
        batch: &TrajectoryStore<A>,
        n: usize,
        gamma: f64,
        mut visit: impl FnMut(usize, &[f64], f64, &mut [f64], &mut [f64]),
    ) {
        let longest = batch.iter().map(|t| t.len()).max().unwrap_or(0);
        let mut offset = 0;
        for trajectory in batch.iter() {
            let t_len = trajectory.len();
            self.running.clear();
            self.running.resize(n, 0.0);
            let mut discount = 1.0;
            let rows = self.features[offset * n..(offset + t_len) * n].chunks_exact(n);
            for (t, (phi, &reward)) in rows.zip(trajectory.rewards()).enumerate() {
                for (s, f) in self.running.iter_mut().zip(phi) {
                    *s += f;
                }
                visit(
                    t,
                    &self.running,
                    discount * reward,
                    &mut self.baseline,
                    &mut self.denominators,
                );
                discount *= gamma;
            }
            for t in t_len..longest {
                visit(
                    t,
                    &self.running,
                    0.0,
                    &mut self.baseline,
                    &mut self.denominators,
                );
            }
            offset += t_len;
        }
    }

    /// eNAC: [w; J] solving ((1/N) Phi' Phi + r diag(1, .., 1, 0)) [w; J] = (1/N) Phi' R with
    /// rows Phi_i = [G_i', 1] (without the baseline, Phi_i = G_i' and the ridge is on every
    /// coordinate); w into `direction`. Returns the system's 1-norm condition number.
    fn enac(
        &mut self,
        episodes: usize,
        n: usize,
        baseline: bool,
        ridge: f64,
        solve: &SolveOptions,
    ) -> Result<f64, LstdError> {
        let q = n + usize::from(baseline);
        self.normal.clear();
        self.normal.resize(q * q, 0.0);
        self.rhs.clear();
        self.rhs.resize(q, 0.0);
        let weight = 1.0 / episodes as f64;
        let row = |score: &[f64], j: usize| if j < n { score[j] } else { 1.0 };
        for (score, &r) in self.scores.chunks_exact(n).zip(&self.returns) {
            for j in 0..q {
                let phi_j = row(score, j);
                self.rhs[j] += weight * phi_j * r;
                for i in 0..q {
                    self.normal[j * q + i] += weight * row(score, i) * phi_j;
                }
            }
        }
        for k in 0..n {
            self.normal[k * q + k] += ridge;
        }
        let normal = MatRef::from_column_major_slice(&self.normal, q, q);
        let solution = Statistics::from_parts(normal, &self.rhs)?.solve_with(solve)?;
        self.direction.copy_from_slice(&solution.w[..n]);
        Ok(solution.condition)
    }
}

/// sum_t gamma^t r_{t+1}.
fn discounted_return(rewards: &[f64], gamma: f64) -> f64 {
    let mut discount = 1.0;
    let mut total = 0.0;
    for &r in rewards {
        total += discount * r;
        discount *= gamma;
    }
    total
}

/// numerator / denominator in place, 0 where the denominator is 0 (no episode informs that
/// coordinate at that step, and its numerator is 0 too).
fn optimal_baseline(numerators: &mut [f64], denominators: &[f64]) {
    for (b, &d) in numerators.iter_mut().zip(denominators) {
        *b = if d > 0.0 { *b / d } else { 0.0 };
    }
}

/// x <- x / N.
fn scale(x: &mut [f64], episodes: usize) {
    let weight = 1.0 / episodes as f64;
    for v in x {
        *v *= weight;
    }
}

#[cfg(test)]
mod tests {
    //! Exact expectations by enumeration: on a short deterministic chain every trajectory and
    //! its probability is known, so E[g] is a finite sum.

    use lstdq::{EpisodeEnd, SolveOptions};

    use super::Workspace;
    use crate::{
        GradientEstimator, LearningConstants, LinearSoftmax, Policy, PolicyGradientConfig,
        RecordedTrajectory, Trajectory, TrajectoryStore,
    };

    const GAMMA: f64 = 0.9;
    /// The chain's positions are 0..=3; position 3 is terminal.
    const GOAL: usize = 3;
    const START: usize = 1;
    const HORIZON: usize = 3;

    /// One trajectory of the chain: from START, action 1 moves right and action 0 left (the
    /// wall at 0 holds), arriving at GOAL pays 2 and ends the episode, arriving at 0 pays
    /// 0.5, any other move -0.3; at most HORIZON steps (then truncated). Observations are
    /// one-hot over the positions 0..=2 (terminal: zeros).
    #[derive(Debug, Clone)]
    struct Path {
        positions: Vec<usize>,
        actions: Vec<usize>,
        rewards: Vec<f64>,
        terminal: bool,
    }

    fn one_hot(position: usize) -> Vec<f64> {
        let mut x = vec![0.0; GOAL];
        if position < GOAL {
            x[position] = 1.0;
        }
        x
    }

    /// Every path of the chain, by depth-first enumeration.
    fn paths() -> Vec<Path> {
        fn extend(path: Path, out: &mut Vec<Path>) {
            if path.terminal || path.actions.len() == HORIZON {
                out.push(path);
                return;
            }
            let here = *path.positions.last().unwrap();
            for action in 0..2 {
                let next = if action == 1 {
                    here + 1
                } else {
                    here.saturating_sub(1)
                };
                let reward = match next {
                    GOAL => 2.0,
                    0 => 0.5,
                    _ => -0.3,
                };
                let mut longer = path.clone();
                longer.positions.push(next);
                longer.actions.push(action);
                longer.rewards.push(reward);
                longer.terminal = next == GOAL;
                extend(longer, out);
            }
        }
        let mut out = Vec::new();
        let empty = Path {
            positions: vec![START],
            actions: Vec::new(),
            rewards: Vec::new(),
            terminal: false,
        };
        extend(empty, &mut out);
        out
    }

    fn probability(policy: &LinearSoftmax, theta: &[f64], path: &Path) -> f64 {
        path.actions
            .iter()
            .zip(&path.positions)
            .map(|(a, &s)| policy.log_probability(theta, &one_hot(s), a))
            .sum::<f64>()
            .exp()
    }

    fn discounted(path: &Path) -> f64 {
        path.rewards
            .iter()
            .enumerate()
            .map(|(t, r)| GAMMA.powi(t as i32) * r)
            .sum()
    }

    /// J(theta) = E[sum_t gamma^t r_{t+1}], exactly.
    fn objective(policy: &LinearSoftmax, theta: &[f64]) -> f64 {
        paths()
            .iter()
            .map(|path| probability(policy, theta, path) * discounted(path))
            .sum()
    }

    /// grad J by central differences of the exact J (error about 1e-11 at h = 1e-5).
    fn exact_gradient(policy: &LinearSoftmax, theta: &[f64]) -> Vec<f64> {
        (0..theta.len())
            .map(|j| {
                let (mut plus, mut minus) = (theta.to_vec(), theta.to_vec());
                plus[j] += 1e-5;
                minus[j] -= 1e-5;
                (objective(policy, &plus) - objective(policy, &minus)) / 2e-5
            })
            .collect()
    }

    fn trajectory(policy: &LinearSoftmax, theta: &[f64], path: &Path) -> Trajectory {
        let t_len = path.actions.len();
        let encodings: Vec<f64> = path.positions[..t_len]
            .iter()
            .flat_map(|&s| one_hot(s))
            .collect();
        let value_features: Vec<f64> = path.positions.iter().flat_map(|&s| one_hot(s)).collect();
        let recorded = RecordedTrajectory {
            episode: 0,
            behaviour_theta: theta,
            sigma: 0.0,
            encodings: &encodings,
            actions: &path.actions,
            behaviour_log_probabilities: None,
            value_features: &value_features,
            rewards: &path.rewards,
            info: None,
            end: if path.terminal {
                EpisodeEnd::Terminal
            } else {
                EpisodeEnd::Truncated
            },
        };
        Trajectory::from_recorded(&recorded, policy).unwrap()
    }

    fn settings(estimator: GradientEstimator, baseline: bool) -> PolicyGradientConfig {
        PolicyGradientConfig {
            constants: LearningConstants {
                gamma: GAMMA,
                max_steps: HORIZON,
                ..LearningConstants::default()
            },
            estimator,
            baseline,
            ..PolicyGradientConfig::default()
        }
    }

    /// The workspace's estimate over the batch `paths` (newest last).
    fn estimate(
        workspace: &mut Workspace,
        policy: &LinearSoftmax,
        theta: &[f64],
        batch: &[&Path],
        settings: &PolicyGradientConfig,
    ) -> Vec<f64> {
        let mut store = TrajectoryStore::new(batch.len());
        for path in batch {
            store.push(trajectory(policy, theta, path));
        }
        let solve = SolveOptions::new(0.0).unwrap();
        workspace
            .estimate(policy, theta, &store, settings, &solve)
            .unwrap()
            .eta
    }

    const THETA: [f64; 3] = [0.4, -0.7, 0.2];

    /// Without baselines both estimators are unbiased: E[g] over every path (N = 1) and over
    /// every ordered pair of paths (N = 2) is grad J, to the 1e-9 that the central
    /// differences and the sums leave (the gradient's entries are of order 0.1).
    #[test]
    fn without_baselines_reinforce_and_gpomdp_are_unbiased_by_enumeration() {
        let policy = LinearSoftmax::new(2, GOAL).unwrap();
        let exact = exact_gradient(&policy, &THETA);
        let all = paths();
        // Variable lengths: the two-step path into the goal and three-step ones.
        assert!(all.iter().any(|p| p.terminal && p.actions.len() == 2));
        assert!(all.iter().any(|p| !p.terminal));
        let total: f64 = all.iter().map(|p| probability(&policy, &THETA, p)).sum();
        assert!((total - 1.0).abs() < 1e-12);
        assert!(exact.iter().all(|g| g.abs() > 1e-2), "{exact:?}");
        let mut workspace = Workspace::default();
        for estimator in [GradientEstimator::Reinforce, GradientEstimator::Gpomdp] {
            let settings = settings(estimator, false);
            let mut single = [0.0; 3];
            for path in &all {
                let p = probability(&policy, &THETA, path);
                let g = estimate(&mut workspace, &policy, &THETA, &[path], &settings);
                for (e, g) in single.iter_mut().zip(g) {
                    *e += p * g;
                }
            }
            let pairs = expectation_over_pairs(&mut workspace, &policy, &all, &settings);
            for k in 0..3 {
                assert!(
                    (single[k] - exact[k]).abs() < 1e-9,
                    "{estimator:?} N = 1, k {k}: {} vs {}",
                    single[k],
                    exact[k]
                );
                assert!(
                    (pairs[k] - exact[k]).abs() < 1e-9,
                    "{estimator:?} N = 2, k {k}: {} vs {}",
                    pairs[k],
                    exact[k]
                );
            }
        }
    }

    /// E[g] over batches of two episodes, by enumerating every ordered pair of paths with its
    /// probability.
    fn expectation_over_pairs(
        workspace: &mut Workspace,
        policy: &LinearSoftmax,
        all: &[Path],
        settings: &PolicyGradientConfig,
    ) -> [f64; 3] {
        let mut pairs = [0.0; 3];
        for first in all {
            for second in all {
                let p = probability(policy, &THETA, first) * probability(policy, &THETA, second);
                let g = estimate(workspace, policy, &THETA, &[first, second], settings);
                for (e, g) in pairs.iter_mut().zip(g) {
                    *e += p * g;
                }
            }
        }
        pairs
    }

    /// The optimal baselines are computed from the episodes they are applied to, so for a
    /// finite batch their estimate is biased: at N = 2 the exact E[g] misses grad J by more
    /// than 1e-3 in some coordinate (which is why `baseline: false` exists for the
    /// unbiasedness check above), while a single episode's baseline cancels its whole
    /// estimate for REINFORCE (b_k = R).
    #[test]
    fn optimal_baselines_are_biased_for_a_finite_batch() {
        let policy = LinearSoftmax::new(2, GOAL).unwrap();
        let exact = exact_gradient(&policy, &THETA);
        let all = paths();
        let mut workspace = Workspace::default();
        for estimator in [GradientEstimator::Reinforce, GradientEstimator::Gpomdp] {
            let settings = settings(estimator, true);
            let pairs = expectation_over_pairs(&mut workspace, &policy, &all, &settings);
            let bias = (0..3)
                .map(|k| (pairs[k] - exact[k]).abs())
                .fold(0.0, f64::max);
            assert!(bias > 1e-3, "{estimator:?}: bias {bias:e}");
        }
        let settings = settings(GradientEstimator::Reinforce, true);
        for path in &all {
            let g = estimate(&mut workspace, &policy, &THETA, &[path], &settings);
            assert!(g.iter().all(|v| v.abs() < 1e-12), "{g:?}");
        }
    }

    /// For one-step episodes S_{i,0} = G_i, so GPOMDP's estimate is REINFORCE's, with and
    /// without the baselines (to rounding).
    #[test]
    fn gpomdp_is_reinforce_for_one_step_episodes() {
        let policy = LinearSoftmax::new(2, GOAL).unwrap();
        let short: Vec<Path> = (0..2)
            .map(|action| Path {
                positions: vec![START, START + 1 - 2 * (1 - action)],
                actions: vec![action],
                rewards: vec![if action == 1 { 1.5 } else { -0.5 }],
                terminal: true,
            })
            .collect();
        let batch = [&short[0], &short[1], &short[1], &short[0], &short[1]];
        let mut workspace = Workspace::default();
        for baseline in [false, true] {
            let r = estimate(
                &mut workspace,
                &policy,
                &THETA,
                &batch,
                &settings(GradientEstimator::Reinforce, baseline),
            );
            let g = estimate(
                &mut workspace,
                &policy,
                &THETA,
                &batch,
                &settings(GradientEstimator::Gpomdp, baseline),
            );
            for k in 0..3 {
                assert!(
                    (r[k] - g[k]).abs() < 1e-14,
                    "baseline {baseline}: {r:?} {g:?}"
                );
            }
            assert!(r.iter().any(|v| v.abs() > 1e-2), "{r:?}");
        }
    }
}
