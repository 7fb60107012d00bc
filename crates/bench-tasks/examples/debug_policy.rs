use bench_tasks::calibration::*;
use bench_tasks::{CrankConfig, CrankTask};
use rand::{Rng, SeedableRng};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seed: u64 = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(0);
    let theta = if args.get(2).map(|s| s == "before").unwrap_or(false) { THETA_BEFORE } else { THETA_AFTER };
    let mut t = CrankTask::new(CrankConfig { episode_length: 20000, ..CrankConfig::default() }, seed).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed + 1);
    let mut obs = t.begin_episode().unwrap().observation;
    for i in 1..=20000 {
        let p = impulse_probability(&theta, &obs);
        let a = usize::from(rng.random::<f64>() < p);
        if a == 1 || i % 500 == 0 {
            let h = t.snake().head();
            let ax = t.snake().sensor().axis;
            println!("{i:>6} a {a} lam {:.2} d {:.2} nu {:.2} p {:.3} head ({:.2},{:.2}) heading {:.1}", obs.lambda, obs.d, obs.nu, p, h.x, h.y, ax.y.atan2(ax.x).to_degrees());
        }
        let o = t.step(a).unwrap();
        obs = o.observation;
        if o.passed { println!("PASS at {i}"); }
        if o.end.is_some() { println!("END {:?} at {i} head {:?}", o.end, t.snake().head()); break; }
    }
}
