//! Off-NAC on the cart-pole of Barto, Sutton and Anderson (Gymnasium's CartPole-v1
//! dynamics), with a linear softmax over normalised observations: the Rust side of the
//! README's "Your own task".
//!
//!     cargo run --release -p nac --example cartpole -- [seed] [total steps]

use nac::{
    Bounds, DeltaScale, Environment, Exploration, Featurised, Learner, LearningConstants,
    LinearBasis, LinearSoftmax, NormalisedObservations, OffNac, OffNacConfig, Policy,
    RunningNormaliser, Step, StepInfo, StepSize,
};
use rand::{Rng, SeedableRng};

/// Gymnasium's CartPole-v1: the state (x, x', angle, angle'), actions push left (0) or right
/// (1), reward 1 per step, terminal when |x| > 2.4 or |angle| > 12 degrees, cut at 500 steps.
#[derive(Default)]
struct CartPole {
    state: [f64; 4],
    steps: usize,
}

impl Environment for CartPole {
    type Observation = Vec<f64>;
    type Action = usize;
    type Error = std::convert::Infallible;

    fn start<R: Rng + ?Sized>(&mut self, rng: &mut R) -> Result<Vec<f64>, Self::Error> {
        self.state = std::array::from_fn(|_| rng.random_range(-0.05..0.05));
        self.steps = 0;
        Ok(self.state.to_vec())
    }

    fn resume(&mut self) -> Option<Vec<f64>> {
        None
    }

    fn step<R: Rng + ?Sized>(
        &mut self,
        a: &usize,
        _: &mut R,
    ) -> Result<Step<Vec<f64>>, Self::Error> {
        let [x, v, angle, omega] = self.state;
        let force = if *a == 1 { 10.0 } else { -10.0 };
        let (cos, sin) = (angle.cos(), angle.sin());
        let temp = (force + 0.05 * omega * omega * sin) / 1.1;
        let alpha = (9.8 * sin - cos * temp) / (0.5 * (4.0 / 3.0 - 0.1 * cos * cos / 1.1));
        let acc = temp - 0.05 * alpha * cos / 1.1;
        self.state = [
            x + 0.02 * v,
            v + 0.02 * acc,
            angle + 0.02 * omega,
            omega + 0.02 * alpha,
        ];
        self.steps += 1;
        let terminal = self.state[0].abs() > 2.4 || self.state[2].abs() > 12f64.to_radians();
        Ok(Step {
            observation: self.state.to_vec(),
            reward: 1.0,
            terminal,
            truncated: self.steps >= 500,
            info: StepInfo::default(),
        })
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let seed: u64 = args.next().map_or(Ok(1), |s| s.parse())?;
    let total: usize = args.next().map_or(Ok(100_000), |s| s.parse())?;
    let var = |name: &str, default: f64| {
        std::env::var(name)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };

    // A bias and the four normalised coordinates: five features, five parameters.
    let features = LinearBasis::new(Bounds::symmetric(4, 3.0)?);
    let policy = Featurised::new(features, LinearSoftmax::new(2, 5)?)?;
    let config = OffNacConfig {
        constants: LearningConstants {
            step_size: StepSize::FisherNormalised {
                alpha: var("ALPHA", 0.1),
                damping: var("EPS", 1e-3),
            },
            gamma: var("GAMMA", 0.99),
            lambda: var("LAMBDA", 0.9),
            delta: var("DELTA", 1e-3),
            delta_scale: DeltaScale::PerSample,
            max_steps: 500,
            ..LearningConstants::default()
        },
        capacity: var("K", 10.0) as usize,
        exploration: Exploration::Constant {
            sigma: var("SIGMA", 0.1),
        },
        ..OffNacConfig::default()
    }
    .validate()?;
    let mut env = NormalisedObservations::new(CartPole::default(), RunningNormaliser::new(4, 5.0)?);
    let mut learner = OffNac::new(policy, vec![0.0; 5], config)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (mut steps, mut returns) = (0, Vec::new());
    let mut solved_at = None;
    while steps < total {
        let record = learner.run_episode(&mut env, &mut rng)?;
        steps += record.steps;
        returns.push(record.total_reward);
        let recent = &returns[returns.len().saturating_sub(20)..];
        if solved_at.is_none() && recent.len() == 20 && recent.iter().sum::<f64>() / 20.0 >= 475.0 {
            solved_at = Some(steps);
        }
    }
    // The test: 10 episodes of the learned target policy, acting by its most probable action.
    let theta = learner.theta().to_vec();
    let mut test = 0.0;
    for _ in 0..10 {
        let mut observation = env.start(&mut rng)?;
        env.normaliser_mut().set_frozen(true);
        loop {
            let mut encoding = vec![0.0; 5];
            learner.policy().encode(&observation, &mut encoding);
            let p1 = learner
                .policy()
                .log_probability(&theta, &encoding, &1)
                .exp();
            let step = env.step(&usize::from(p1 > 0.5), &mut rng)?;
            test += step.reward;
            if step.terminal || step.truncated {
                break;
            }
            observation = step.observation;
        }
    }
    let last: f64 = returns[returns.len().saturating_sub(10)..]
        .iter()
        .sum::<f64>()
        / returns.len().min(10) as f64;
    println!(
        "seed {seed}: {} episodes, {steps} steps, test {:.1} last10 {last:.1} solved {}",
        returns.len(),
        test / 10.0,
        solved_at.map_or("never".into(), |s| format!("{s} steps"))
    );
    Ok(())
}
