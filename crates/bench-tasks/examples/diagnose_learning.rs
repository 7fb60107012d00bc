//! Diagnoses why Table 1's off-NAC learning does or does not work on the crank task
//! (`docs/learning.md` has the findings).
//!
//! `cargo run --release -p bench-tasks --example diagnose_learning -- <command> [key=value ...]`
//!
//! Commands:
//! - `landscape`: Monte-Carlo value of fixed policies (theta_before, theta_after, points on the
//!   line between them, and +-`h` along each coordinate around `theta`): mean steps to the
//!   first wall contact and passes over `seeds` long rollouts of `steps` steps.
//! - `eta`: off-NAC's natural-gradient estimate with theta held fixed at `theta`, after each
//!   of `episodes` episodes (K = 10 stored), over `seeds` runs: direction, |eta|, condition
//!   number, effective sample sizes, impulse counts and the range of p in the store.
//! - `learn`: off-NAC (or on-NAC with `method=on`) from a fixed `theta`, printing every
//!   episode.
//!
//! - `table1`: the experiment runner (`experiments::run`, theta_0 ~ U[-10, 0]^4, the final
//!   test) for `method=off|on` with the given constants over `seeds` run seeds from `seed0`.
//!
//! Keys: `theta=a,b,c,d` (default theta_before), `seeds`, `steps`, `episodes`, `h`,
//! `alpha`, `gamma`, `delta`, `beta`, `step=plain|norm`, `method=off|on`.
use std::collections::HashMap;

use bench_tasks::calibration::{PaperPolicy, rollout};
use bench_tasks::experiments::{LearnerSettings, Method, MethodSettings, run};
use bench_tasks::learning::CrankEnvironment;
use bench_tasks::{CrankConfig, CrankTask};
use hier_policy::{FlatCpgPolicy, THETA_AFTER, THETA_BEFORE};

const IMPULSE: usize = 1;
use nac::{
    EpisodeEnd, Exploration, Learner, LearningConstants, OffNac, OffNacConfig, OnNac, OnNacConfig,
    Policy, StartWeights, StepSize, Trajectory,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

struct Args {
    map: HashMap<String, String>,
}

impl Args {
    fn f(&self, k: &str, default: f64) -> Res<f64> {
        Ok(self
            .map
            .get(k)
            .map(|s| s.parse())
            .transpose()?
            .unwrap_or(default))
    }
    fn u(&self, k: &str, default: usize) -> Res<usize> {
        Ok(self
            .map
            .get(k)
            .map(|s| s.parse())
            .transpose()?
            .unwrap_or(default))
    }
    fn s(&self, k: &str, default: &str) -> String {
        self.map.get(k).cloned().unwrap_or_else(|| default.into())
    }
    fn theta(&self) -> Res<[f64; 4]> {
        match self.map.get("theta") {
            None => Ok(THETA_BEFORE),
            Some(s) => {
                let v: Vec<f64> = s.split(',').map(|x| x.parse()).collect::<Result<_, _>>()?;
                Ok(v.try_into().map_err(|_| "theta needs four numbers")?)
            }
        }
    }
    fn step_size(&self) -> Res<StepSize> {
        let alpha = self.f("alpha", 2.0)?;
        Ok(match self.s("step", "norm").as_str() {
            "plain" => StepSize::Plain { alpha },
            _ => StepSize::Normalised { alpha },
        })
    }
    fn constants(&self) -> Res<LearningConstants> {
        Ok(LearningConstants {
            step_size: self.step_size()?,
            gamma: self.f("gamma", 0.99)?,
            lambda: 0.999,
            delta: self.f("delta", 1e-6)?,
            max_steps: 3000,
            ..LearningConstants::default()
        })
    }
    fn off_config(&self) -> Res<OffNacConfig> {
        Ok(OffNacConfig {
            constants: self.constants()?,
            capacity: 10,
            initial_trajectories: 0,
            iterations: 1,
            exploration: Exploration::Constant { sigma: 0.0 },
            start_weights: StartWeights::InitialState,
            ..OffNacConfig::default()
        })
    }
    fn on_config(&self) -> Res<OnNacConfig> {
        Ok(OnNacConfig {
            constants: self.constants()?,
            forgetting: self.f("beta", 0.0)?,
        })
    }
}

fn main() -> Res<()> {
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let command = raw.first().cloned().unwrap_or_else(|| "landscape".into());
    let mut map = HashMap::new();
    for kv in raw.iter().skip(1) {
        let (k, v) = kv.split_once('=').ok_or("expected key=value")?;
        map.insert(k.to_string(), v.to_string());
    }
    let args = Args { map };
    match command.as_str() {
        "landscape" => landscape(&args),
        "eta" => eta(&args),
        "learn" => learn(&args),
        "table1" => table1(&args),
        other => Err(format!("unknown command {other}").into()),
    }
}

/// Mean steps to the first contact (capped at `steps`), passes and impulses.
fn value(theta: [f64; 4], seeds: u64, steps: usize) -> Res<(f64, f64, f64)> {
    let config = CrankConfig::default();
    let (mut t, mut passes, mut imp) = (0.0, 0.0, 0.0);
    for seed in 0..seeds {
        let s = rollout(
            &config,
            1000 + seed,
            &mut PaperPolicy { theta },
            steps,
            false,
        )?;
        t += s.first_contact_step.unwrap_or(steps) as f64;
        passes += s.passes as f64;
        imp += s.impulses as f64;
    }
    let n = seeds as f64;
    Ok((t / n, passes / n, imp / n))
}

fn landscape(args: &Args) -> Res<()> {
    let seeds = args.u("seeds", 20)? as u64;
    let steps = args.u("steps", 15_000)?;
    let h = args.f("h", 10.0)?;
    let theta = args.theta()?;
    println!(
        "# mean steps to first contact (cap {steps}), mean passes, mean impulses; {seeds} seeds"
    );
    for c in [0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5] {
        let th: [f64; 4] =
            std::array::from_fn(|i| THETA_BEFORE[i] + c * (THETA_AFTER[i] - THETA_BEFORE[i]));
        let (t, p, i) = value(th, seeds, steps)?;
        println!("line c={c:.2} theta={th:.2?}: steps {t:.0} passes {p:.2} impulses {i:.1}");
    }
    for c in [0.5, 1.5, 2.0] {
        let th: [f64; 4] = std::array::from_fn(|i| c * THETA_AFTER[i]);
        let (t, p, i) = value(th, seeds, steps)?;
        println!("scaled {c:.2} x theta_after: steps {t:.0} passes {p:.2} impulses {i:.1}");
    }
    let (t0, p0, i0) = value(theta, seeds, steps)?;
    println!("centre theta={theta:?}: steps {t0:.0} passes {p0:.2} impulses {i0:.1}");
    for j in 0..4 {
        let mut plus = theta;
        let mut minus = theta;
        plus[j] += h;
        minus[j] -= h;
        let (tp, pp, ip) = value(plus, seeds, steps)?;
        let (tm, pm, im) = value(minus, seeds, steps)?;
        println!(
            "theta_{} +{h}: steps {tp:.0} passes {pp:.2} imp {ip:.1} | -{h}: steps {tm:.0} passes {pm:.2} imp {im:.1} | dSteps/dtheta {:.1}",
            j + 1,
            (tp - tm) / (2.0 * h)
        );
    }
    Ok(())
}

/// Impulses, min and max p (at `theta`), whether it crashed.
fn describe(policy: &FlatCpgPolicy, theta: &[f64], t: &Trajectory) -> (usize, f64, f64, bool) {
    let e = policy.encoding_dim();
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for k in 0..t.len() {
        let p = policy
            .log_probability(theta, &t.encodings()[k * e..(k + 1) * e], &IMPULSE)
            .exp();
        lo = lo.min(p);
        hi = hi.max(p);
    }
    let impulses = t.actions().iter().filter(|&&a| a == IMPULSE).count();
    (impulses, lo, hi, t.end() == EpisodeEnd::Terminal)
}

fn unit(v: &[f64]) -> Vec<f64> {
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    v.iter().map(|x| x / n).collect()
}

fn eta(args: &Args) -> Res<()> {
    let seeds = args.u("seeds", 5)? as u64;
    let episodes = args.u("episodes", 20)?;
    let theta = args.theta()?.to_vec();
    let policy = FlatCpgPolicy::four();
    let config = args.off_config()?.validate()?;
    let mut mean_dir = [0.0; 4];
    for seed in 0..seeds {
        let mut env = CrankEnvironment::new(CrankTask::new(CrankConfig::default(), 500 + seed)?);
        let mut rng = ChaCha8Rng::seed_from_u64(900 + seed);
        let mut learner = OffNac::new(policy, theta.clone(), config.clone())?;
        println!("# seed {seed}, theta held at {theta:?}");
        for l in 0..episodes {
            let rec = learner.run_episode(&mut env, &mut rng);
            learner.set_theta(&theta)?;
            let rec = match rec {
                Ok(r) => r,
                Err(e) => {
                    println!("ep {l}: {e}");
                    continue;
                }
            };
            let newest = learner.store().get(1).expect("stored");
            let (imp, lo, hi, crash) = describe(&policy, &theta, newest);
            let stored_imp: usize = learner
                .store()
                .iter()
                .map(|t| t.actions().iter().filter(|&&a| a == IMPULSE).count())
                .sum();
            let stored_crash = learner
                .store()
                .iter()
                .filter(|t| t.end() == EpisodeEnd::Terminal)
                .count();
            let Some(g) = rec.last_gradient() else {
                println!("ep {l}: the critic failed, theta held");
                continue;
            };
            let dir = unit(&g.eta);
            if l == episodes - 1 {
                for (m, d) in mean_dir.iter_mut().zip(&dir) {
                    *m += d / seeds as f64;
                }
            }
            println!(
                "ep {l:>2} T {:>4} crash {} imp {imp:>2} p [{lo:.1e},{hi:.1e}] | store imp {stored_imp:>3} crashes {stored_crash} | |eta| {:.3e} dir {:+.2?} v {:+.3?} cond {:.1e} ess_traj {:.2} ess_steps {:.0}",
                rec.steps,
                u8::from(crash),
                g.eta.iter().map(|x| x * x).sum::<f64>().sqrt(),
                dir,
                g.value_weights,
                g.condition,
                g.effective_trajectories,
                g.effective_steps,
            );
        }
        println!("# Fisher information of the store at theta:");
        print_fisher(&policy, &theta, learner.store());
    }
    println!("mean final direction over seeds: {mean_dir:+.2?}");
    Ok(())
}

/// F = sum_t p_t (1 - p_t) cos^2(Lambda_t - 1.5) x_t x_t' over the stored steps, the Fisher
/// information of the impulse policy; prints its eigenvalues and eigenvectors.
fn print_fisher(policy: &FlatCpgPolicy, theta: &[f64], store: &nac::TrajectoryStore) {
    let e = policy.encoding_dim();
    let mut f = [[0.0; 4]; 4];
    for t in store.iter() {
        for k in 0..t.len() {
            let enc = &t.encodings()[k * e..(k + 1) * e];
            let p = policy.log_probability(theta, enc, &IMPULSE).exp();
            let w = p * (1.0 - p) * enc[0] * enc[0];
            for i in 0..4 {
                for j in 0..4 {
                    f[i][j] += w * enc[1 + i] * enc[1 + j];
                }
            }
        }
    }
    let (values, vectors) = jacobi_eigen(f);
    for (value, vector) in values.iter().zip(&vectors) {
        println!("  eigenvalue {value:.3e} eigenvector {vector:+.2?}");
    }
}

/// Eigenvalues (descending) and unit eigenvectors of a symmetric 4 x 4 matrix (cyclic Jacobi).
fn jacobi_eigen(mut a: [[f64; 4]; 4]) -> ([f64; 4], [[f64; 4]; 4]) {
    let mut v = [[0.0; 4]; 4];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _ in 0..100 {
        for p in 0..4 {
            for q in p + 1..4 {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                let phi = 0.5 * (2.0 * a[p][q]).atan2(a[q][q] - a[p][p]);
                let (s, c) = phi.sin_cos();
                for k in 0..4 {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..4 {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vp, vq) = (row[p], row[q]);
                    row[p] = c * vp - s * vq;
                    row[q] = s * vp + c * vq;
                }
            }
        }
    }
    let mut order: Vec<usize> = (0..4).collect();
    order.sort_by(|&i, &j| a[j][j].total_cmp(&a[i][i]));
    let values = std::array::from_fn(|k| a[order[k]][order[k]]);
    let vectors = std::array::from_fn(|k| std::array::from_fn(|i| v[i][order[k]]));
    (values, vectors)
}

fn learn(args: &Args) -> Res<()> {
    let seeds = args.u("seeds", 3)? as u64;
    let episodes = args.u("episodes", 60)?;
    let theta = args.theta()?.to_vec();
    let policy = FlatCpgPolicy::four();
    for seed in 0..seeds {
        let env = CrankEnvironment::new(CrankTask::new(CrankConfig::default(), 700 + seed)?);
        let rng = ChaCha8Rng::seed_from_u64(800 + seed);
        if args.s("method", "off") == "on" {
            let l = OnNac::new(policy, theta.clone(), args.on_config()?.validate()?)?;
            learn_with(l, env, rng, seed, episodes)?;
        } else {
            let l = OffNac::new(policy, theta.clone(), args.off_config()?.validate()?)?;
            learn_with(l, env, rng, seed, episodes)?;
        }
    }
    Ok(())
}

/// Prints the learning trace of either learner.
fn learn_with<L>(
    mut learner: L,
    mut env: CrankEnvironment,
    mut rng: ChaCha8Rng,
    seed: u64,
    episodes: usize,
) -> Res<()>
where
    L: Learner,
    L::Policy: Policy<Observation = hier_policy::CpgObservation, Action = usize>,
{
    let (mut passes, mut crashes) = (0, 0);
    for l in 0..episodes {
        let rec = learner.run_episode(&mut env, &mut rng)?;
        passes += rec.successes;
        crashes += usize::from(rec.terminal);
        let eta = rec.eta().map(unit).unwrap_or_default();
        println!(
            "seed {seed} ep {l:>3} T {:>4} fresh {} crash {} pass {} theta {:+.2?} eta_dir {:+.2?}",
            rec.steps,
            u8::from(rec.started_fresh),
            u8::from(rec.terminal),
            rec.successes,
            rec.theta,
            eta
        );
    }
    println!("seed {seed}: passes {passes} crashes {crashes}");
    Ok(())
}

fn table1(args: &Args) -> Res<()> {
    let seeds = args.u("seeds", 5)? as u64;
    let seed0 = args.u("seed0", 0)? as u64;
    let episodes = args.u("episodes", 150)?;
    let method = if args.s("method", "off") == "on" {
        Method::OnNac
    } else {
        Method::OffNac
    };
    let mut settings = MethodSettings::paper(method);
    let d = args.constants()?;
    let constants = settings.constants_mut();
    constants.step_size = d.step_size;
    constants.gamma = d.gamma;
    constants.delta = d.delta;
    if let LearnerSettings::OnNac(c) = &mut settings.learner {
        c.forgetting = args.f("beta", 0.0)?;
    }
    let (mut successes, mut firsts) = (0, Vec::new());
    for seed in seed0..seed0 + seeds {
        let mut passes = 0;
        let out = run(&settings, seed, episodes, &mut |e| passes += e.successes)?;
        let last = out
            .episodes
            .last()
            .map(|e| e.theta.clone())
            .unwrap_or_default();
        successes += usize::from(out.success);
        if let Some(f) = out.first_pass {
            firsts.push(f as f64);
        }
        println!(
            "{} seed {seed}: theta0 {:+.2?} first pass {:?} passes in learning {passes} final {:+.2?} test {:?} success {}",
            method.name(),
            out.theta0,
            out.first_pass,
            last,
            out.evaluation,
            out.success
        );
    }
    let mean_first = firsts.iter().sum::<f64>() / firsts.len().max(1) as f64;
    println!(
        "SUMMARY {} {:?}: success {successes}/{seeds}, runs with a pass {}/{seeds}, mean first pass {mean_first:.1}",
        method.name(),
        args.map,
        firsts.len()
    );
    Ok(())
}
