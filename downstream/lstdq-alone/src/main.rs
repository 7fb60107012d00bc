//! A critic solve with lstdq alone: off-policy LSTDQ(lambda) (Algorithm 1) on a two-state
//! chain whose values are known in closed form.
//!
//! The chain: state 0 and state 1 alternate, the reward is 1 on leaving state 0 and 0 on
//! leaving state 1, one action, tabular features. With gamma = 0.5 the values are
//! Q(0) = 1 / (1 - gamma^2) = 4/3 and Q(1) = gamma Q(0) = 2/3; rho = 1 (the behaviour is
//! the target policy), so the off-policy statistics are the on-policy ones.

use lstdq::{EpisodeEnd, LstdParams, QTrajectory, StatisticsBuilder};

fn main() -> Result<(), lstdq::LstdError> {
    let steps = 200;
    let q = 2;
    let mut features = Vec::with_capacity(q * (steps + 1));
    let mut rewards = Vec::with_capacity(steps);
    for t in 0..=steps {
        let state = t % 2;
        features.extend([
            f64::from(u8::from(state == 0)),
            f64::from(u8::from(state == 1)),
        ]);
        if t < steps {
            rewards.push(if state == 0 { 1.0 } else { 0.0 });
        }
    }
    let rho = vec![1.0; steps + 1];
    let params = LstdParams::new(0.5, 0.7, 1e-9)?;
    let mut builder = StatisticsBuilder::new(q, params)?;
    builder.add(&QTrajectory::new(q, &features, &rewards, EpisodeEnd::Truncated).with_rho(&rho))?;
    let w = builder.finish().solve(params.delta())?.w;
    println!("lstdq alone: w = {w:?}, expected [4/3, 2/3]");
    assert!((w[0] - 4.0 / 3.0).abs() < 1e-6 && (w[1] - 2.0 / 3.0).abs() < 1e-6);
    Ok(())
}
