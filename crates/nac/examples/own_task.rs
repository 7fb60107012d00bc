//! The README's "Your own task" in Rust: off-NAC with a linear softmax over a Fourier basis
//! on a task of your own (here a one-dimensional walk to a goal).
use nac::{Bounds, Environment, Featurised, FourierBasis, Learner, LinearSoftmax, OffNac};
use nac::{LearningConstants, OffNacConfig, Policy, Step, StepInfo, StepSize};
use rand::{Rng, SeedableRng};

/// Walk left (0) or right (1) on [0, 1] from 0.5; reaching 1 pays 1 and ends the episode.
struct Walk(f64);

impl Environment for Walk {
    type Observation = Vec<f64>;
    type Action = usize;
    type Error = std::convert::Infallible;
    fn start<R: Rng + ?Sized>(&mut self, _: &mut R) -> Result<Vec<f64>, Self::Error> {
        self.0 = 0.5;
        Ok(vec![self.0])
    }
    fn resume(&mut self) -> Option<Vec<f64>> {
        None
    }
    fn step<R: Rng + ?Sized>(
        &mut self,
        a: &usize,
        _: &mut R,
    ) -> Result<Step<Vec<f64>>, Self::Error> {
        self.0 = (self.0 + if *a == 1 { 0.1 } else { -0.1 }).clamp(0.0, 1.0);
        let done = self.0 >= 1.0;
        let info = StepInfo::default();
        let reward = if done { 1.0 } else { 0.0 };
        Ok(Step {
            observation: vec![self.0],
            reward,
            terminal: done,
            truncated: false,
            info,
        })
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let basis = FourierBasis::new(Bounds::new(vec![0.0], vec![1.0])?, 3)?; // 4 features
    let policy = Featurised::new(basis, LinearSoftmax::new(2, 4)?)?;
    let step_size = StepSize::FisherNormalised {
        alpha: 0.3,
        damping: 1e-3,
    };
    let constants = LearningConstants {
        step_size,
        gamma: 0.95,
        max_steps: 200,
        ..Default::default()
    };
    let config = OffNacConfig {
        constants,
        ..OffNacConfig::default()
    }
    .validate()?;
    let mut learner = OffNac::new(policy, vec![0.0; 4], config)?;
    let mut rng = rand::rngs::StdRng::seed_from_u64(1);
    let mut steps = Vec::new();
    for _ in 0..60 {
        steps.push(learner.run_episode(&mut Walk(0.5), &mut rng)?.steps);
    }
    let encoding = &mut [0.0; 4];
    learner.policy().encode(&vec![0.5], encoding);
    let right = learner
        .policy()
        .log_probability(learner.theta(), encoding, &1)
        .exp();
    println!(
        "episode lengths {:?} ... {:?}; pi(right | 0.5) = {right:.3}",
        &steps[..5],
        &steps[55..]
    );
    Ok(())
}
