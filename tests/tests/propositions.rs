//! The paper's Propositions 1 and 2, checked by exact enumeration on random small MDPs.
//!
//! Expectations are sums over every trajectory weighted by its probability. The statistics
//! are linear in the start weights, so a trajectory's probability is passed as its start
//! weight and one builder sums sum_tau P(tau) A(tau) directly.

mod common;

use common::{Chooser, Mdp, Path, mat_vec, rel_diff, seeded_config};
use lstdq::{
    AdvantageTrajectory, EpisodeEnd, LstdParams, QTrajectory, RestartConvention, Statistics,
    StatisticsBuilder,
};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Enumeration stays below this many trajectories per expectation.
const MAX_PATHS: usize = 30_000;

fn end_of(terminal: bool) -> EpisodeEnd {
    if terminal {
        EpisodeEnd::Terminal
    } else {
        EpisodeEnd::Truncated
    }
}

/// The longest horizon (at most `wanted`) whose enumeration fits in `MAX_PATHS`.
fn fitting_horizon(states: usize, actions: usize, wanted: usize) -> usize {
    let mut h = wanted;
    while h > 1 && (states * actions).pow(h as u32 + 1) > MAX_PATHS {
        h -= 1;
    }
    h
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Critic {
    /// LSTDQ(lambda) on phi(s, a) (Algorithm 1).
    Q,
    /// LSTD-Q(lambda) on [psi(s); adv(s, a)] (section 2.4).
    Advantage,
}

impl Critic {
    fn dim(self, mdp: &Mdp) -> usize {
        match self {
            Critic::Q => mdp.q,
            Critic::Advantage => mdp.p + mdp.m,
        }
    }
}

/// Adds one path to `builder` with the given start weights; `off_policy` uses rho = pi / b,
/// otherwise rho = 1.
fn add_path(
    builder: &mut StatisticsBuilder,
    mdp: &Mdp,
    critic: Critic,
    path: &Path,
    g: &[f64],
    off_policy: bool,
    end: EpisodeEnd,
) {
    match critic {
        Critic::Q => {
            let (features, rewards, rho) = mdp.q_arrays(path);
            let mut traj = QTrajectory::new(mdp.q, &features, &rewards, end).with_start_weights(g);
            if off_policy {
                traj = traj.with_rho(&rho);
            }
            builder.add(&traj).unwrap();
        }
        Critic::Advantage => {
            let (psi, adv, rewards, rho) = mdp.advantage_arrays(path);
            let mut traj = AdvantageTrajectory::new(mdp.p, &psi, mdp.m, &adv, &rewards, end)
                .with_start_weights(g);
            if off_policy {
                traj = traj.with_rho(&rho);
            }
            builder.add_advantage(&traj).unwrap();
        }
    }
}

/// E_mu[statistics] with start weight g_0 only, rho = pi / b when `who` is the behaviour.
fn expected_statistics(
    mdp: &Mdp,
    critic: Critic,
    params: LstdParams,
    who: Chooser,
    end: EpisodeEnd,
) -> Statistics {
    let mut builder = StatisticsBuilder::new(critic.dim(mdp), params).unwrap();
    let t_len = mdp.horizon;
    let mut g = vec![0.0; t_len];
    for path in mdp.enumerate(t_len, None) {
        g[0] = mdp.start[path.s[0]] * mdp.conditional_probability(&path, who);
        add_path(
            &mut builder,
            mdp,
            critic,
            &path,
            &g,
            who == Chooser::Behaviour,
            end,
        );
    }
    builder.finish()
}

fn assert_close(x: &Statistics, y: &Statistics, tol: f64) -> Result<(), TestCaseError> {
    let da = rel_diff(&mat_vec(x.a()), &mat_vec(y.a()));
    let db = rel_diff(x.b(), y.b());
    prop_assert!(da < tol, "A differs by {da:e} (relative)");
    prop_assert!(db < tol, "b differs by {db:e} (relative)");
    Ok(())
}

fn mdp_strategy() -> impl Strategy<Value = (u64, usize, usize, usize, usize, usize, usize)> {
    (
        any::<u64>(),
        2usize..=4,
        2usize..=3,
        2usize..=5,
        1usize..=4,
        1usize..=3,
        1usize..=3,
    )
}

proptest! {
    #![proptest_config(seeded_config(40, 0x5eed_0001))]

    /// Proposition 1 (eq. 17): E_b[A-bar] = E_pi[A] and E_b[b-bar] = E_pi[b], relative 1e-9,
    /// for off-policy LSTDQ(lambda) and LSTD-Q(lambda) with g_0 = 1.
    #[test]
    fn proposition_1_importance_weighted_statistics_are_unbiased(
        (seed, s, a, h, q, p, m) in mdp_strategy(),
        gamma in 0.0f64..=1.0, lambda in 0.0f64..=1.0,
        terminal in any::<bool>(), advantage in any::<bool>(),
    ) {
        let horizon = fitting_horizon(s, a, h);
        let mdp = Mdp::random(seed, s, a, horizon, q, p, m, false);
        let critic = if advantage { Critic::Advantage } else { Critic::Q };
        let params = LstdParams::new(gamma, lambda, 0.0).unwrap();
        let end = end_of(terminal);
        let on = expected_statistics(&mdp, critic, params, Chooser::Target, end);
        let off = expected_statistics(&mdp, critic, params, Chooser::Behaviour, end);
        assert_close(&off, &on, 1e-9)?;
    }

    /// Proposition 1 with non-anticipating start weights g_t = f(s_t) (docs/critics.md).
    /// Eq. 20 (restart from the state): E_b[A-bar] = sum_k sum_s P_b(s_k = s) f(s)
    /// E_pi[A^(T-k) | s_0 = s]. Algorithm 1 as printed: the k = 0 term as before, and for
    /// k >= 1, sum_{s,a} P_b(s_k = s, a_k = a) f(s) E_pi[A^(T-k) | s_0 = s, a_0 = a].
    #[test]
    fn proposition_1_with_state_dependent_start_weights(
        (seed, s, a, h, q, p, m) in mdp_strategy(),
        gamma in 0.0f64..=1.0, lambda in 0.0f64..=1.0,
        terminal in any::<bool>(), advantage in any::<bool>(), literal in any::<bool>(),
    ) {
        let horizon = fitting_horizon(s, a, h);
        let mdp = Mdp::random(seed, s, a, horizon, q, p, m, false);
        let critic = if advantage { Critic::Advantage } else { Critic::Q };
        let restart = if literal { RestartConvention::Algorithm1Literal } else { RestartConvention::StateRestart };
        let params = LstdParams::new(gamma, lambda, 0.0).unwrap().with_restart(restart);
        let end = end_of(terminal);
        let dim = critic.dim(&mdp);

        // Left: E_b of the off-policy statistics with g_t = f(s_t), weighted by P_b(tau).
        let mut left = StatisticsBuilder::new(dim, params).unwrap();
        for path in mdp.enumerate(horizon, None) {
            let prob = mdp.start[path.s[0]] * mdp.conditional_probability(&path, Chooser::Behaviour);
            let g: Vec<f64> = (0..horizon).map(|t| prob * mdp.f[path.s[t]]).collect();
            add_path(&mut left, &mdp, critic, &path, &g, true, end);
        }
        let left = left.finish();

        // Right: on-policy statistics of the sub-trajectories from each restart.
        let mut right = StatisticsBuilder::new(dim, params).unwrap();
        let mut state_dist = mdp.start.clone(); // P_b(s_k = s)
        for k in 0..horizon {
            let rest = horizon - k;
            let mut g = vec![0.0; rest];
            for s0 in 0..mdp.states {
                for path in mdp.enumerate(rest, Some(s0)) {
                    let cond = mdp.conditional_probability(&path, Chooser::Target);
                    g[0] = if k == 0 || restart == RestartConvention::StateRestart {
                        state_dist[s0] * mdp.f[s0] * cond
                    } else {
                        let a0 = path.a[0];
                        state_dist[s0] * mdp.behaviour[s0][a0] * mdp.f[s0] * cond / mdp.pi[s0][a0]
                    };
                    add_path(&mut right, &mdp, critic, &path, &g, false, end);
                }
            }
            let mut next = vec![0.0; mdp.states];
            for s0 in 0..mdp.states {
                for a0 in 0..mdp.actions {
                    for s1 in 0..mdp.states {
                        next[s1] += state_dist[s0] * mdp.behaviour[s0][a0] * mdp.transition[s0][a0][s1];
                    }
                }
            }
            state_dist = next;
        }
        let right = right.finish();
        assert_close(&left, &right, 1e-9)?;
    }
}

/// The off-policy solution from `k` sampled behaviour trajectories, and a CLT standard error
/// of each of its entries: with u_k = A*^{-1} (b^k - A^k w*), whose mean is exactly zero by
/// Proposition 1, w-bar_K - w* = A-bar^{-1} A* mean(u), so to first order each entry's
/// standard error is sd(u_i) / sqrt(K). `None` when the sampled system cannot be solved.
fn sampled_solution(
    mdp: &Mdp,
    critic: Critic,
    params: LstdParams,
    k: usize,
    seed: u64,
    exact: &Statistics,
    exact_w: &[f64],
) -> Option<(Vec<f64>, Vec<f64>)> {
    let dim = critic.dim(mdp);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut builder = StatisticsBuilder::new(dim, params).unwrap();
    let mut total = Statistics::zeros(dim).unwrap();
    let mut g = vec![0.0; mdp.horizon];
    g[0] = 1.0;
    let mut sum_u = vec![0.0; dim];
    let mut sum_u2 = vec![0.0; dim];
    for _ in 0..k {
        let path = mdp.sample(&mut rng, Chooser::Behaviour);
        add_path(
            &mut builder,
            mdp,
            critic,
            &path,
            &g,
            true,
            EpisodeEnd::Truncated,
        );
        let one = builder.finish();
        let residual: Vec<f64> = (0..dim)
            .map(|i| one.b()[i] - (0..dim).map(|j| one.a()[(i, j)] * exact_w[j]).sum::<f64>())
            .collect();
        let u = Statistics::from_parts(exact.a(), &residual)
            .unwrap()
            .solve(0.0)
            .unwrap()
            .w;
        for i in 0..dim {
            sum_u[i] += u[i];
            sum_u2[i] += u[i] * u[i];
        }
        total.merge(&one).unwrap();
    }
    let w = total.solve(0.0).ok()?.w;
    let kf = k as f64;
    let se = (0..dim)
        .map(|i| {
            let mean = sum_u[i] / kf;
            ((sum_u2[i] / kf - mean * mean).max(0.0) / kf).sqrt()
        })
        .collect();
    Some((w, se))
}

proptest! {
    #![proptest_config(seeded_config(12, 0x5eed_0002))]

    /// Proposition 2: the off-policy solution from K behaviour trajectories approaches the
    /// exact solution w* = E_pi[A]^{-1} E_pi[b] as K grows. The behaviour is (pi + uniform)/2,
    /// so rho <= 2 and the weights' variance is bounded; MDPs whose exact A has a condition
    /// number above 100 are skipped. Seeds are fixed (the proptest seed and each case's
    /// sampling seeds). Checks: at K = 10^4 every entry of w-bar_K is within 7.5 standard
    /// errors of w* (5 sigma of the CLT, times 1.5 for the first-order factor
    /// A-bar^{-1} A*, which is within a few per cent of I at this K; a 5-sigma miss has
    /// probability below 1e-6 per entry), and the relative error is smaller than at K = 10^2.
    #[test]
    fn proposition_2_off_policy_solution_converges(
        (seed, s, a, h, q, p, m) in mdp_strategy(),
        gamma in 0.5f64..=0.99, lambda in 0.0f64..=1.0, advantage in any::<bool>(),
    ) {
        let horizon = fitting_horizon(s, a, h);
        let mdp = Mdp::random(seed, s, a, horizon, q, p, m, true);
        let critic = if advantage { Critic::Advantage } else { Critic::Q };
        let params = LstdParams::new(gamma, lambda, 0.0).unwrap();
        let exact = expected_statistics(&mdp, critic, params, Chooser::Target, EpisodeEnd::Truncated);
        let solved = exact.solve(0.0);
        prop_assume!(solved.as_ref().is_ok_and(|s| s.condition < 100.0));
        let exact_w = solved.unwrap().w;
        let small = sampled_solution(&mdp, critic, params, 100, seed ^ 1, &exact, &exact_w)
            .map_or(f64::INFINITY, |(w, _)| rel_diff(&w, &exact_w));
        let (w, se) = sampled_solution(&mdp, critic, params, 10_000, seed ^ 2, &exact, &exact_w)
            .expect("the sampled system at K = 10^4 is solvable");
        let large = rel_diff(&w, &exact_w);
        println!("K = 100: {small:.3e}, K = 10000: {large:.3e}");
        for i in 0..w.len() {
            let bound = 7.5 * se[i] + 1e-12;
            prop_assert!((w[i] - exact_w[i]).abs() <= bound,
                "entry {i}: |{} - {}| > {bound:e}", w[i], exact_w[i]);
        }
        prop_assert!(large < small, "error at K = 10^4 ({large:e}) not below K = 10^2 ({small:e})");
    }
}
