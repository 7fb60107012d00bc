//! Small tasks for the integration tests: a random finite MDP with exact dynamic programming,
//! and a chain walk.

#![allow(dead_code)]

use nac::{Environment, LinearSoftmax, Policy, Step, StepInfo};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[derive(Debug, thiserror::Error)]
#[error("the test task never fails")]
pub struct NeverFails;

/// An episodic MDP with `states` non-terminal states and `actions` actions: from (s, a) it
/// terminates with probability `terminate[s][a]`, otherwise moves to s' with probability
/// `next[s][a][s']`; the reward r(s, a) is deterministic. Observations are the feature
/// vectors `features[s]`.
#[derive(Debug, Clone)]
pub struct FiniteMdp {
    pub states: usize,
    pub actions: usize,
    pub start: Vec<f64>,
    pub next: Vec<Vec<Vec<f64>>>,
    pub terminate: Vec<Vec<f64>>,
    pub reward: Vec<Vec<f64>>,
    pub features: Vec<Vec<f64>>,
    state: Option<usize>,
}

fn draw_index<R: Rng + ?Sized>(weights: &[f64], rng: &mut R) -> usize {
    let total: f64 = weights.iter().sum();
    let mut u = rng.random::<f64>() * total;
    for (i, w) in weights.iter().enumerate() {
        if u < *w {
            return i;
        }
        u -= w;
    }
    weights.len() - 1
}

impl FiniteMdp {
    /// A random MDP (seeded), with features: a constant and `extra` random coordinates.
    pub fn random(seed: u64, states: usize, actions: usize, extra: usize) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let simplex = |n: usize, rng: &mut ChaCha8Rng| {
            let w: Vec<f64> = (0..n).map(|_| rng.random::<f64>() + 0.05).collect();
            let s: f64 = w.iter().sum();
            w.into_iter().map(|x| x / s).collect::<Vec<f64>>()
        };
        let start = simplex(states, &mut rng);
        let next = (0..states)
            .map(|_| (0..actions).map(|_| simplex(states, &mut rng)).collect())
            .collect();
        let terminate = (0..states)
            .map(|_| (0..actions).map(|_| rng.random_range(0.15..0.5)).collect())
            .collect();
        let reward = (0..states)
            .map(|_| (0..actions).map(|_| rng.random_range(-1.0..1.0)).collect())
            .collect();
        let features = (0..states)
            .map(|_| {
                std::iter::once(1.0)
                    .chain((0..extra).map(|_| rng.random_range(-1.0..1.0)))
                    .collect()
            })
            .collect();
        Self {
            states,
            actions,
            start,
            next,
            terminate,
            reward,
            features,
            state: None,
        }
    }

    /// The exact natural gradient F^{-1} grad J of J = E[sum_t r_{t+1}] (no discount) for the
    /// linear softmax policy at theta, by dynamic programming:
    /// d = mu_0' (I - P_pi)^{-1} (expected visits), V = (I - P_pi)^{-1} r_pi,
    /// Q(s, a) = r(s, a) + sum_s' P(s' | s, a) V(s'), grad J = sum_s d(s) sum_a pi grad log pi Q,
    /// F = sum_s d(s) sum_a pi grad log pi grad log pi'.
    /// Returns (eta*, grad J, J).
    pub fn exact_natural_gradient(
        &self,
        policy: &LinearSoftmax,
        theta: &[f64],
    ) -> (Vec<f64>, Vec<f64>, f64) {
        let (n, k) = (self.states, policy.parameter_dim());
        let pi: Vec<Vec<f64>> = (0..n)
            .map(|s| {
                (0..self.actions)
                    .map(|a| policy.log_probability(theta, &self.features[s], &a).exp())
                    .collect()
            })
            .collect();
        // M = I - P_pi (non-terminal part).
        let mut m = vec![vec![0.0; n]; n];
        let mut r_pi = vec![0.0; n];
        for s in 0..n {
            m[s][s] += 1.0;
            for a in 0..self.actions {
                r_pi[s] += pi[s][a] * self.reward[s][a];
                for s2 in 0..n {
                    m[s][s2] -= pi[s][a] * (1.0 - self.terminate[s][a]) * self.next[s][a][s2];
                }
            }
        }
        let v = solve(&m, &r_pi);
        let mt: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| m[j][i]).collect()).collect();
        let d = solve(&mt, &self.start);
        let j: f64 = (0..n).map(|s| self.start[s] * v[s]).sum();
        let mut grad = vec![0.0; k];
        let mut fisher = vec![vec![0.0; k]; k];
        let mut score = vec![0.0; k];
        for s in 0..n {
            for a in 0..self.actions {
                let q = self.reward[s][a]
                    + (1.0 - self.terminate[s][a])
                        * (0..n).map(|s2| self.next[s][a][s2] * v[s2]).sum::<f64>();
                policy.compatible_features(theta, &self.features[s], &a, 0..k, &mut score);
                for i in 0..k {
                    grad[i] += d[s] * pi[s][a] * score[i] * q;
                    for l in 0..k {
                        fisher[i][l] += d[s] * pi[s][a] * score[i] * score[l];
                    }
                }
            }
        }
        (solve(&fisher, &grad), grad, j)
    }
}

/// Gaussian elimination with partial pivoting for the small exact systems above.
pub fn solve(a: &[Vec<f64>], b: &[f64]) -> Vec<f64> {
    let n = b.len();
    let mut m: Vec<Vec<f64>> = a
        .iter()
        .zip(b)
        .map(|(row, &bi)| {
            let mut r = row.clone();
            r.push(bi);
            r
        })
        .collect();
    for col in 0..n {
        let pivot = (col..n)
            .max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))
            .unwrap();
        m.swap(col, pivot);
        for row in col + 1..n {
            let f = m[row][col] / m[col][col];
            for c in col..=n {
                m[row][c] -= f * m[col][c];
            }
        }
    }
    let mut x = vec![0.0; n];
    for row in (0..n).rev() {
        let s: f64 = (row + 1..n).map(|c| m[row][c] * x[c]).sum();
        x[row] = (m[row][n] - s) / m[row][row];
    }
    x
}

impl Environment for FiniteMdp {
    type Observation = Vec<f64>;
    type Action = usize;
    type Error = NeverFails;

    fn start<R: Rng + ?Sized>(&mut self, rng: &mut R) -> Result<Vec<f64>, NeverFails> {
        let s = draw_index(&self.start, rng);
        self.state = Some(s);
        Ok(self.features[s].clone())
    }

    fn resume(&mut self) -> Option<Vec<f64>> {
        None
    }

    fn step<R: Rng + ?Sized>(
        &mut self,
        action: &usize,
        rng: &mut R,
    ) -> Result<Step<Vec<f64>>, NeverFails> {
        let action = *action;
        let s = self.state.expect("started");
        let reward = self.reward[s][action];
        if rng.random::<f64>() < self.terminate[s][action] {
            self.state = None;
            return Ok(Step {
                observation: vec![0.0; self.features[s].len()],
                reward,
                terminal: true,
                truncated: false,
                info: StepInfo::default(),
            });
        }
        let s2 = draw_index(&self.next[s][action], rng);
        self.state = Some(s2);
        Ok(Step {
            observation: self.features[s2].clone(),
            reward,
            terminal: false,
            truncated: false,
            info: StepInfo::default(),
        })
    }
}

/// A chain walk: positions 0..length-1, start at 0, goal length-1 (terminal). Action 1 moves
/// right, action 0 left (position 0 is a wall); with probability `slip` the move is reversed.
/// Reward -1 per step; reaching the goal is a success event, bumping into the left wall a
/// collision event. Observation: the one-hot vector of the position over the length - 1
/// non-terminal positions (a tabular softmax policy and a tabular value basis).
#[derive(Debug, Clone)]
pub struct Chain {
    pub length: usize,
    pub slip: f64,
    position: Option<usize>,
}

impl Chain {
    pub fn new(length: usize, slip: f64) -> Self {
        Self {
            length,
            slip,
            position: None,
        }
    }

    fn observe(&self, position: usize) -> Vec<f64> {
        let mut x = vec![0.0; self.length - 1];
        if position + 1 < self.length {
            x[position] = 1.0;
        }
        x
    }
}

impl Environment for Chain {
    type Observation = Vec<f64>;
    type Action = usize;
    type Error = NeverFails;

    fn start<R: Rng + ?Sized>(&mut self, _rng: &mut R) -> Result<Vec<f64>, NeverFails> {
        self.position = Some(0);
        Ok(self.observe(0))
    }

    fn resume(&mut self) -> Option<Vec<f64>> {
        None
    }

    fn step<R: Rng + ?Sized>(
        &mut self,
        action: &usize,
        rng: &mut R,
    ) -> Result<Step<Vec<f64>>, NeverFails> {
        let action = *action;
        let position = self.position.expect("started");
        let right = (action == 1) != (rng.random::<f64>() < self.slip);
        let mut info = StepInfo::default();
        let next = if right {
            position + 1
        } else if position == 0 {
            info.collision = true;
            0
        } else {
            position - 1
        };
        let terminal = next + 1 == self.length;
        info.success = terminal;
        self.position = Some(next);
        Ok(Step {
            observation: self.observe(next),
            reward: -1.0,
            terminal,
            truncated: false,
            info,
        })
    }
}
