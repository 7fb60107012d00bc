//! Hierarchical off-NAC end to end on a toy CPG task: each iteration trains exactly the
//! layer that the release schedule drew, and the other layers stay frozen.

use hier_policy::{CpgObservation, HierarchicalCpgPolicy, LayerRelease, cpg::IMPULSE};
use nac::{
    Environment, Learner, LearningConstants, OffNac, OffNacConfig, Step, StepInfo, StepSize,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The CPG phase advances by 2 pi / 50 per step and the wall reading wanders; an impulse
/// while the wall is on the left (nu < pi) costs -1 and counts as a collision.
struct ToyCpg {
    state: CpgObservation,
}

impl Environment for ToyCpg {
    type Observation = CpgObservation;
    type Action = usize;
    type Error = std::convert::Infallible;
    fn start<R: Rng + ?Sized>(&mut self, rng: &mut R) -> Result<CpgObservation, Self::Error> {
        self.state = CpgObservation {
            lambda: 0.0,
            d: rng.random_range(0.2..1.0),
            nu: rng.random_range(0.0..6.2),
        };
        Ok(self.state)
    }
    fn resume(&mut self) -> Option<CpgObservation> {
        None
    }
    fn step<R: Rng + ?Sized>(
        &mut self,
        action: &usize,
        rng: &mut R,
    ) -> Result<Step<CpgObservation>, Self::Error> {
        let action = *action;
        let bad = action == IMPULSE && self.state.nu < std::f64::consts::PI;
        self.state.lambda += std::f64::consts::TAU / 50.0;
        self.state.d = (self.state.d + rng.random_range(-0.05..0.05)).clamp(0.0, 1.2);
        self.state.nu =
            (self.state.nu + rng.random_range(-0.2..0.2)).rem_euclid(std::f64::consts::TAU);
        Ok(Step {
            observation: self.state,
            reward: if bad { -1.0 } else { 0.0 },
            terminal: false,
            truncated: false,
            info: StepInfo {
                collision: bad,
                success: false,
            },
        })
    }
}

#[test]
fn each_iteration_trains_only_the_released_layer() {
    let policy = HierarchicalCpgPolicy::new();
    let tree = policy.tree();
    let config = OffNacConfig {
        constants: LearningConstants {
            step_size: StepSize::Normalised { alpha: 0.2 },
            gamma: 0.99,
            lambda: 0.9,
            delta: 1e-3,
            max_steps: 300,
            ..LearningConstants::default()
        },
        capacity: 10,
        initial_trajectories: 2,
        iterations: 2,
        ..OffNacConfig::default()
    }
    .validate()
    .unwrap();
    // Compressed release means so that all five layers come up within 40 episodes.
    let release = LayerRelease::new(tree, 2, vec![2.0, 10.0, 18.0, 26.0, 34.0], 4.0).unwrap();
    let mut learner = OffNac::new(policy, policy.initial_theta([25.0, 25.0]), config)
        .unwrap()
        .with_block_schedule(Box::new(release));
    let mut env = ToyCpg {
        state: CpgObservation::default(),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut theta = learner.theta().to_vec();
    let mut layers = Vec::new();
    for _ in 0..40 {
        let record = learner.run_episode(&mut env, &mut rng).unwrap();
        for iteration in &record.iterations {
            let layer = tree.layer_of(iteration.block()).expect("a whole layer");
            let gradient = iteration.gradient().expect("the toy critic solves");
            assert_eq!(gradient.eta.len(), 1 << layer);
            layers.push(layer);
        }
        // Only coordinates of layers trained in this episode moved.
        for (j, (old, new)) in theta.iter().zip(&record.theta).enumerate() {
            if old != new {
                assert!(
                    record
                        .iterations
                        .iter()
                        .any(|i| i.step_factor().is_some() && i.block().contains(&j)),
                    "parameter {j}"
                );
            }
        }
        theta = record.theta.clone();
    }
    // The release moves down the tree: the early draws are mostly layer 1, the late ones deep.
    let early = layers[..10].iter().sum::<usize>() as f64 / 10.0;
    let late = layers[layers.len() - 10..].iter().sum::<usize>() as f64 / 10.0;
    println!("layers drawn: {layers:?}");
    assert!(early < 2.0 && late > 4.0, "early {early}, late {late}");
}
