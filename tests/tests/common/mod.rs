//! Small finite MDPs, exact enumeration of their trajectories, and sampling.

#![allow(dead_code)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A finite MDP with a fixed horizon, linear features, a target policy pi and a behaviour b.
#[derive(Debug, Clone)]
pub struct Mdp {
    pub states: usize,
    pub actions: usize,
    pub horizon: usize,
    /// p0[s]
    pub start: Vec<f64>,
    /// transition[s][a][s']
    pub transition: Vec<Vec<Vec<f64>>>,
    /// reward[s][a][s']
    pub reward: Vec<Vec<Vec<f64>>>,
    /// pi[s][a]
    pub pi: Vec<Vec<f64>>,
    /// b[s][a], strictly positive
    pub behaviour: Vec<Vec<f64>>,
    /// q features of each (s, a), for LSTDQ(lambda)
    pub q: usize,
    pub phi: Vec<Vec<Vec<f64>>>,
    /// p state features psi(s) and m advantage features of (s, a), for LSTD-Q(lambda)
    pub p: usize,
    pub m: usize,
    pub psi: Vec<Vec<f64>>,
    pub adv: Vec<Vec<Vec<f64>>>,
    /// A non-anticipating start-weight function f(s) >= 0.
    pub f: Vec<f64>,
}

fn simplex(rng: &mut ChaCha8Rng, n: usize, floor: f64) -> Vec<f64> {
    let raw: Vec<f64> = (0..n).map(|_| floor + rng.random_range(0.0..1.0)).collect();
    let s: f64 = raw.iter().sum();
    raw.into_iter().map(|x| x / s).collect()
}

impl Mdp {
    /// A random MDP. `pi_floor` and `b_floor` keep the policies away from zero; with
    /// `b_near_pi` the behaviour is (pi + uniform) / 2, so that rho <= 2 / (pi floor).
    pub fn random(
        seed: u64,
        states: usize,
        actions: usize,
        horizon: usize,
        q: usize,
        p: usize,
        m: usize,
        b_near_pi: bool,
    ) -> Self {
        let mut r = ChaCha8Rng::seed_from_u64(seed);
        let start = simplex(&mut r, states, 0.1);
        let transition = (0..states)
            .map(|_| {
                (0..actions)
                    .map(|_| simplex(&mut r, states, 0.05))
                    .collect()
            })
            .collect();
        let reward = (0..states)
            .map(|_| {
                (0..actions)
                    .map(|_| (0..states).map(|_| r.random_range(-1.0..1.0)).collect())
                    .collect()
            })
            .collect();
        let pi: Vec<Vec<f64>> = (0..states).map(|_| simplex(&mut r, actions, 0.2)).collect();
        let behaviour = if b_near_pi {
            pi.iter()
                .map(|row| row.iter().map(|x| 0.5 * x + 0.5 / actions as f64).collect())
                .collect()
        } else {
            (0..states).map(|_| simplex(&mut r, actions, 0.2)).collect()
        };
        let phi = (0..states)
            .map(|_| {
                (0..actions)
                    .map(|_| (0..q).map(|_| r.random_range(-1.0..1.0)).collect())
                    .collect()
            })
            .collect();
        let psi = (0..states)
            .map(|_| (0..p).map(|_| r.random_range(-1.0..1.0)).collect())
            .collect();
        let adv = (0..states)
            .map(|_| {
                (0..actions)
                    .map(|_| (0..m).map(|_| r.random_range(-1.0..1.0)).collect())
                    .collect()
            })
            .collect();
        let f = (0..states).map(|_| r.random_range(0.0..1.0)).collect();
        Self {
            states,
            actions,
            horizon,
            start,
            transition,
            reward,
            pi,
            behaviour,
            q,
            phi,
            p,
            m,
            psi,
            adv,
            f,
        }
    }

    /// Number of complete trajectories s_0 a_0 ... s_T a_T.
    pub fn trajectory_count(&self, horizon: usize) -> usize {
        (self.states * self.actions).pow(horizon as u32 + 1)
    }
}

/// One trajectory s_0, a_0, ..., s_T, a_T (a_T is the action at the last state, needed for
/// the LSTDQ bootstrap phi(s_T, a_T)).
#[derive(Debug, Clone)]
pub struct Path {
    pub s: Vec<usize>,
    pub a: Vec<usize>,
}

impl Path {
    pub fn horizon(&self) -> usize {
        self.s.len() - 1
    }
}

/// Which policy chooses the actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Chooser {
    Target,
    Behaviour,
}

impl Mdp {
    pub fn policy(&self, who: Chooser) -> &Vec<Vec<f64>> {
        match who {
            Chooser::Target => &self.pi,
            Chooser::Behaviour => &self.behaviour,
        }
    }

    /// Probability of `path` under `who`, given its first state (the start distribution is
    /// not included).
    pub fn conditional_probability(&self, path: &Path, who: Chooser) -> f64 {
        let mu = self.policy(who);
        let t_len = path.horizon();
        let mut prob = 1.0;
        for t in 0..t_len {
            prob *= mu[path.s[t]][path.a[t]] * self.transition[path.s[t]][path.a[t]][path.s[t + 1]];
        }
        prob * mu[path.s[t_len]][path.a[t_len]]
    }

    /// Every path of the given horizon starting from `first` (or from every state).
    pub fn enumerate(&self, horizon: usize, first: Option<usize>) -> Vec<Path> {
        let mut out = Vec::new();
        let starts: Vec<usize> = match first {
            Some(s) => vec![s],
            None => (0..self.states).collect(),
        };
        let pairs = self.states * self.actions;
        for &s0 in &starts {
            let count = self.actions * pairs.pow(horizon as u32);
            for mut code in 0..count {
                let mut s = vec![s0];
                let mut a = vec![code % self.actions];
                code /= self.actions;
                for _ in 0..horizon {
                    s.push(code % self.states);
                    code /= self.states;
                    a.push(code % self.actions);
                    code /= self.actions;
                }
                out.push(Path { s, a });
            }
        }
        out
    }

    /// Samples one path of the MDP's horizon under `who`.
    pub fn sample(&self, rng: &mut ChaCha8Rng, who: Chooser) -> Path {
        let mu = self.policy(who);
        let draw = |rng: &mut ChaCha8Rng, w: &[f64]| {
            let u: f64 = rng.random_range(0.0..1.0);
            let mut acc = 0.0;
            for (i, x) in w.iter().enumerate() {
                acc += x;
                if u < acc {
                    return i;
                }
            }
            w.len() - 1
        };
        let mut s = vec![draw(rng, &self.start)];
        let mut a = vec![draw(rng, &mu[s[0]])];
        for t in 0..self.horizon {
            let next = draw(rng, &self.transition[s[t]][a[t]]);
            s.push(next);
            a.push(draw(rng, &mu[next]));
        }
        Path { s, a }
    }

    /// Features phi_0..phi_T, rewards r_1..r_T and rho_0..rho_T of a path, for LSTDQ(lambda).
    pub fn q_arrays(&self, path: &Path) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let t_len = path.horizon();
        let mut features = Vec::with_capacity((t_len + 1) * self.q);
        for t in 0..=t_len {
            features.extend_from_slice(&self.phi[path.s[t]][path.a[t]]);
        }
        let rewards = (0..t_len)
            .map(|t| self.reward[path.s[t]][path.a[t]][path.s[t + 1]])
            .collect();
        let rho = (0..=t_len)
            .map(|t| self.pi[path.s[t]][path.a[t]] / self.behaviour[path.s[t]][path.a[t]])
            .collect();
        (features, rewards, rho)
    }

    /// State features psi_0..psi_T, advantage features adv_0..adv_{T-1}, rewards and
    /// rho_0..rho_{T-1}, for LSTD-Q(lambda).
    pub fn advantage_arrays(&self, path: &Path) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let t_len = path.horizon();
        let mut psi = Vec::new();
        for t in 0..=t_len {
            psi.extend_from_slice(&self.psi[path.s[t]]);
        }
        let mut adv = Vec::new();
        for t in 0..t_len {
            adv.extend_from_slice(&self.adv[path.s[t]][path.a[t]]);
        }
        let rewards = (0..t_len)
            .map(|t| self.reward[path.s[t]][path.a[t]][path.s[t + 1]])
            .collect();
        let rho = (0..t_len)
            .map(|t| self.pi[path.s[t]][path.a[t]] / self.behaviour[path.s[t]][path.a[t]])
            .collect();
        (psi, adv, rewards, rho)
    }
}

/// The comparison helpers shared by every test suite of the workspace.
pub use off_nac_tests::{mat_vec, rel_diff, seeded_config};
