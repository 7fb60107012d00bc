//! A short off-NAC run (Algorithm 2) with nac alone: a two-armed bandit as a one-step
//! episodic task (arm 1 pays 1, arm 0 pays 0) and nac's `LinearSoftmax` policy, started
//! preferring the bad arm.

use nac::{
    Environment, Learner, LearningConstants, LinearSoftmax, OffNac, OffNacConfig, Step, StepInfo,
    StepSize,
};
use rand::{Rng, SeedableRng};

struct Bandit;

impl Environment for Bandit {
    type Observation = Vec<f64>;
    type Action = usize;
    type Error = std::convert::Infallible;

    fn start<R: Rng + ?Sized>(&mut self, _: &mut R) -> Result<Vec<f64>, Self::Error> {
        Ok(vec![1.0])
    }

    fn resume(&mut self) -> Option<Vec<f64>> {
        None
    }

    fn step<R: Rng + ?Sized>(
        &mut self,
        action: &usize,
        _: &mut R,
    ) -> Result<Step<Vec<f64>>, Self::Error> {
        let a = *action;
        Ok(Step {
            observation: vec![1.0],
            reward: a as f64,
            terminal: true,
            truncated: false,
            info: StepInfo {
                collision: a == 0,
                success: a == 1,
            },
        })
    }
}

fn main() -> Result<(), nac::NacError> {
    let config = OffNacConfig {
        constants: LearningConstants {
            step_size: StepSize::Normalised { alpha: 0.5 },
            gamma: 1.0,
            max_steps: 1,
            ..LearningConstants::default()
        },
        ..OffNacConfig::default()
    }
    .validate()?;
    // theta is the logit of arm 0 against arm 1.
    let mut learner = OffNac::new(LinearSoftmax::new(2, 1)?, vec![2.0], config)?;
    let mut rng = rand::rngs::StdRng::seed_from_u64(1);
    let mut successes = 0;
    for _ in 0..30 {
        successes += learner.run_episode(&mut Bandit, &mut rng)?.successes;
    }
    let theta = learner.theta()[0];
    println!("nac alone: 30 episodes, {successes} on the paying arm, theta {theta:.3} (from 2)");
    assert!(theta < 0.0, "it learned to prefer arm 1");
    Ok(())
}
