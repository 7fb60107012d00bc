//! Random trajectories for the tests, generated from a seed.

#![allow(dead_code)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// An owned trajectory for LSTDQ(lambda).
pub struct OwnedQ {
    pub q: usize,
    pub features: Vec<f64>,
    pub rewards: Vec<f64>,
    pub rho: Vec<f64>,
    pub g: Vec<f64>,
}

/// An owned trajectory for LSTD-Q(lambda).
pub struct OwnedAdv {
    pub p: usize,
    pub m: usize,
    pub psi: Vec<f64>,
    pub adv: Vec<f64>,
    pub rewards: Vec<f64>,
    pub rho: Vec<f64>,
    pub g: Vec<f64>,
}

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// Features in [-1, 1], rewards in [-1, 1], rho in [0.2, 2] (some exactly 0 when `zeros`),
/// start weights: g_0 = 1 and a few random restarts.
pub fn random_q(seed: u64, q: usize, t: usize) -> OwnedQ {
    let mut r = rng(seed);
    OwnedQ {
        q,
        features: (0..(t + 1) * q)
            .map(|_| r.random_range(-1.0..1.0))
            .collect(),
        rewards: (0..t).map(|_| r.random_range(-1.0..1.0)).collect(),
        rho: (0..=t).map(|_| r.random_range(0.2..2.0)).collect(),
        g: (0..t)
            .map(|i| {
                if i == 0 {
                    1.0
                } else if r.random_bool(0.2) {
                    r.random_range(0.0..1.0)
                } else {
                    0.0
                }
            })
            .collect(),
    }
}

pub fn random_adv(seed: u64, p: usize, m: usize, t: usize) -> OwnedAdv {
    let mut r = rng(seed);
    OwnedAdv {
        p,
        m,
        psi: (0..(t + 1) * p)
            .map(|_| r.random_range(-1.0..1.0))
            .collect(),
        adv: (0..t * m).map(|_| r.random_range(-1.0..1.0)).collect(),
        rewards: (0..t).map(|_| r.random_range(-1.0..1.0)).collect(),
        rho: (0..t).map(|_| r.random_range(0.2..2.0)).collect(),
        g: (0..t)
            .map(|i| {
                if i == 0 {
                    1.0
                } else if r.random_bool(0.2) {
                    r.random_range(0.0..1.0)
                } else {
                    0.0
                }
            })
            .collect(),
    }
}

/// The comparison helpers shared by every test suite of the workspace.
#[allow(unused_imports)] // Not every suite uses both.
pub use off_nac_tests::{mat_vec, rel_diff};
