//! Every invalid configuration and input gets its own error.

mod common;

use std::ops::Range;

use common::Chain;
use nac::{
    BlockSchedule, ConfigError, Environment, EpisodeEnd, Exploration, Iteration, Learner,
    LearningConstants, LinearSoftmax, LstdError, NacError, OffNac, OffNacConfig, OnNacConfig,
    Policy, RecordedTrajectory, SigmaSchedule, StartWeightRule, Step, StepInfo, StepSize,
    Trajectory,
};
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn off(change: impl FnOnce(&mut OffNacConfig)) -> Result<(), ConfigError> {
    let mut config = OffNacConfig::default();
    change(&mut config);
    config.validate().map(|_| ())
}

#[test]
fn invalid_off_nac_configurations() {
    assert!(off(|_| {}).is_ok());
    assert_eq!(off(|c| c.capacity = 0), Err(ConfigError::ZeroCapacity));
    assert_eq!(
        off(|c| c.initial_trajectories = 11),
        Err(ConfigError::InitialExceedsCapacity {
            initial: 11,
            capacity: 10
        })
    );
    assert!(off(|c| c.initial_trajectories = 10).is_ok());
    assert_eq!(off(|c| c.iterations = 0), Err(ConfigError::ZeroIterations));
    for alpha in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            off(|c| c.constants.step_size = StepSize::Plain { alpha }),
            Err(ConfigError::InvalidStepSize { .. })
        ));
        assert!(matches!(
            off(|c| c.constants.step_size = StepSize::Normalised { alpha }),
            Err(ConfigError::InvalidStepSize { .. })
        ));
    }
    for sigma in [-0.1, f64::NAN] {
        assert!(matches!(
            off(|c| c.exploration = Exploration::Constant { sigma }),
            Err(ConfigError::InvalidSigma { .. })
        ));
        assert!(matches!(
            off(|c| c.exploration = Exploration::hyperbolic(sigma)),
            Err(ConfigError::InvalidSigma { .. })
        ));
    }
    assert_eq!(
        off(|c| c.exploration = Exploration::Hyperbolic {
            sigma0: 2.0,
            scale: 0.0
        }),
        Err(ConfigError::InvalidSigmaScale { scale: 0.0 })
    );
    for bad in [-0.01, 1.01, f64::NAN] {
        assert!(matches!(
            off(|c| c.constants.gamma = bad),
            Err(ConfigError::Critic(LstdError::InvalidParameter {
                name: "gamma",
                ..
            }))
        ));
        assert!(matches!(
            off(|c| c.constants.lambda = bad),
            Err(ConfigError::Critic(LstdError::InvalidParameter {
                name: "lambda",
                ..
            }))
        ));
    }
    assert!(
        off(|c| {
            c.constants.gamma = 0.0;
            c.constants.lambda = 1.0;
        })
        .is_ok()
    );
    for delta in [-1e-9, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            off(|c| c.constants.delta = delta),
            Err(ConfigError::Critic(LstdError::InvalidParameter {
                name: "delta",
                ..
            }))
        ));
    }
    assert!(off(|c| c.constants.delta = 0.0).is_ok());
    assert_eq!(
        off(|c| c.constants.max_steps = 0),
        Err(ConfigError::ZeroMaxSteps)
    );
    assert!(matches!(
        off(|c| c.constants.max_condition = 1.0),
        Err(ConfigError::Critic(LstdError::InvalidParameter {
            name: "max_condition",
            ..
        }))
    ));
}

#[test]
fn invalid_on_nac_configurations() {
    let on = |change: fn(&mut OnNacConfig)| {
        let mut config = OnNacConfig::default();
        change(&mut config);
        config.validate().map(|_| ())
    };
    assert!(on(|_| {}).is_ok());
    assert!(matches!(
        on(|c| c.forgetting = 1.5),
        Err(ConfigError::InvalidForgetting { .. })
    ));
    assert!(matches!(
        on(|c| c.forgetting = -0.5),
        Err(ConfigError::InvalidForgetting { .. })
    ));
    assert!(matches!(
        on(|c| c.constants.step_size = StepSize::Plain { alpha: 0.0 }),
        Err(ConfigError::InvalidStepSize { .. })
    ));
    assert!(matches!(
        on(|c| c.constants.gamma = 2.0),
        Err(ConfigError::Critic(LstdError::InvalidParameter {
            name: "gamma",
            ..
        }))
    ));
    assert!(matches!(
        on(|c| c.constants.lambda = -1.0),
        Err(ConfigError::Critic(LstdError::InvalidParameter {
            name: "lambda",
            ..
        }))
    ));
    assert!(matches!(
        on(|c| c.constants.delta = -1.0),
        Err(ConfigError::Critic(LstdError::InvalidParameter {
            name: "delta",
            ..
        }))
    ));
    assert_eq!(
        on(|c| c.constants.max_steps = 0),
        Err(ConfigError::ZeroMaxSteps)
    );
}

fn learner(config: OffNacConfig) -> OffNac<LinearSoftmax> {
    OffNac::new(
        LinearSoftmax::new(2, 7).unwrap(),
        vec![0.0; 7],
        config.validate().unwrap(),
    )
    .unwrap()
}

/// A softmax policy whose sampler can be rigged to return an impossible or out-of-range action.
#[derive(Clone, Copy)]
struct Rigged {
    inner: LinearSoftmax,
    action: usize,
    impossible: bool,
}

impl Policy for Rigged {
    type Observation = Vec<f64>;
    type Action = usize;
    fn action_count(&self) -> usize {
        2
    }
    fn parameter_dim(&self) -> usize {
        self.inner.parameter_dim()
    }
    fn encoding_dim(&self) -> usize {
        self.inner.encoding_dim()
    }
    fn value_dim(&self) -> usize {
        self.inner.value_dim()
    }
    fn encode(&self, o: &Vec<f64>, e: &mut [f64]) {
        self.inner.encode(o, e)
    }
    fn value_features(&self, o: &Vec<f64>, f: &mut [f64]) {
        self.inner.value_features(o, f)
    }
    fn log_probability(&self, theta: &[f64], e: &[f64], a: &usize) -> f64 {
        if self.impossible && *a == self.action {
            f64::NEG_INFINITY
        } else {
            self.inner.log_probability(theta, e, a)
        }
    }
    fn compatible_features(
        &self,
        theta: &[f64],
        e: &[f64],
        a: &usize,
        b: Range<usize>,
        f: &mut [f64],
    ) -> f64 {
        self.inner.compatible_features(theta, e, a, b, f)
    }
    fn sample<R: Rng + ?Sized>(&self, _: &[f64], _: &[f64], _: &mut R) -> usize {
        self.action
    }
}

/// A chain that can be told to fail, or to return a NaN reward or observation.
struct Faulty {
    chain: Chain,
    fault: Fault,
}

#[derive(PartialEq)]
enum Fault {
    Fails,
    NanReward,
    NanObservation,
}

impl Environment for Faulty {
    type Observation = Vec<f64>;
    type Action = usize;
    type Error = std::io::Error;
    fn start<R: Rng + ?Sized>(&mut self, rng: &mut R) -> Result<Vec<f64>, std::io::Error> {
        Ok(self.chain.start(rng).unwrap())
    }
    fn resume(&mut self) -> Option<Vec<f64>> {
        None
    }
    fn step<R: Rng + ?Sized>(
        &mut self,
        action: &usize,
        rng: &mut R,
    ) -> Result<Step<Vec<f64>>, std::io::Error> {
        let mut step = self.chain.step(action, rng).unwrap();
        match self.fault {
            Fault::Fails => return Err(std::io::Error::other("simulator blew up")),
            Fault::NanReward => step.reward = f64::NAN,
            Fault::NanObservation => step.observation[0] = f64::NAN,
        }
        Ok(step)
    }
}

#[test]
fn invalid_inputs_while_learning() {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let config = OffNacConfig {
        constants: LearningConstants {
            max_steps: 20,
            ..LearningConstants::default()
        },
        ..OffNacConfig::default()
    };
    let valid = config.clone().validate().unwrap();
    let policy = LinearSoftmax::new(2, 7).unwrap();
    assert!(matches!(
        OffNac::new(policy, vec![0.0; 6], valid.clone()),
        Err(NacError::ParameterLength {
            expected: 7,
            found: 6
        })
    ));
    assert!(matches!(
        OffNac::new(
            policy,
            vec![0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0],
            valid.clone()
        ),
        Err(NacError::NonFiniteTheta { index: 1, .. })
    ));

    // A taken action with behaviour probability zero is an error, never an infinite weight.
    let rigged = Rigged {
        inner: policy,
        action: 1,
        impossible: true,
    };
    let mut l = OffNac::new(rigged, vec![0.0; 7], valid.clone()).unwrap();
    let mut chain = Chain::new(8, 0.0);
    assert!(matches!(
        l.run_episode(&mut chain, &mut rng),
        Err(NacError::ZeroBehaviourProbability {
            episode: 0,
            step: 0,
            action,
        }) if action == "1"
    ));
    assert!(l.store().is_empty());
    let rigged = Rigged {
        inner: policy,
        action: 5,
        impossible: false,
    };
    let mut l = OffNac::new(rigged, vec![0.0; 7], valid.clone()).unwrap();
    assert!(matches!(
        l.run_episode(&mut chain, &mut rng),
        Err(NacError::InvalidAction { reason, .. }) if reason == "action 5 is outside 0..2"
    ));

    let mut l = learner(config.clone());
    let mut faulty = Faulty {
        chain: Chain::new(8, 0.0),
        fault: Fault::Fails,
    };
    let err = l.run_episode(&mut faulty, &mut rng).unwrap_err();
    assert!(matches!(
        err,
        NacError::Environment {
            episode: 0,
            step: 0,
            ..
        }
    ));
    assert_eq!(
        std::error::Error::source(&err).unwrap().to_string(),
        "simulator blew up"
    );
    faulty.fault = Fault::NanReward;
    assert!(matches!(
        l.run_episode(&mut faulty, &mut rng),
        Err(NacError::NonFiniteReward { step: 0, .. })
    ));
    faulty.fault = Fault::NanObservation;
    assert!(matches!(
        l.run_episode(&mut faulty, &mut rng),
        Err(NacError::NonFiniteFeature {
            step: 1,
            what: "value features",
            ..
        })
    ));

    // Nothing stored yet: no gradient; a bad block.
    assert!(matches!(
        l.natural_gradient(0..7),
        Err(NacError::NoTrajectories)
    ));
    assert!(matches!(
        l.natural_gradient(3..3),
        Err(NacError::InvalidBlock { .. })
    ));
    assert!(matches!(
        l.natural_gradient(0..8),
        Err(NacError::InvalidBlock {
            end: 8,
            parameter_dim: 7,
            ..
        })
    ));
    assert!(matches!(
        l.set_theta(&[0.0; 3]),
        Err(NacError::ParameterLength { .. })
    ));
}

struct NegativeSigma;
impl SigmaSchedule for NegativeSigma {
    fn sigma(&self, _: usize) -> f64 {
        -1.0
    }
}
struct NegativeWeights;
impl StartWeightRule for NegativeWeights {
    fn start_weights(&self, _: &Trajectory, g: &mut [f64]) {
        g.fill(0.0);
        g[g.len() - 1] = -0.5;
    }
}
struct OutOfRange;
impl BlockSchedule for OutOfRange {
    fn block(&mut self, _: usize, _: usize, n: usize, _: &mut dyn RngCore) -> Range<usize> {
        0..n + 1
    }
}

#[test]
fn invalid_values_from_pluggable_rules() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut chain = Chain::new(8, 0.0);
    let config = OffNacConfig {
        constants: LearningConstants {
            max_steps: 20,
            ..LearningConstants::default()
        },
        ..OffNacConfig::default()
    };
    let mut l = learner(config.clone()).with_sigma_schedule(Box::new(NegativeSigma));
    assert!(
        matches!(l.run_episode(&mut chain, &mut rng), Err(NacError::InvalidSigma { sigma, .. }) if sigma == -1.0)
    );
    let mut l = learner(config.clone()).with_start_weight_rule(Box::new(NegativeWeights));
    assert!(matches!(
        l.run_episode(&mut chain, &mut rng),
        Err(NacError::InvalidStartWeight { step: 19, .. })
    ));
    let mut l = learner(config.clone()).with_block_schedule(Box::new(OutOfRange));
    assert!(matches!(
        l.run_episode(&mut chain, &mut rng),
        Err(NacError::InvalidBlock { end: 8, .. })
    ));
    // The trajectory was stored before the improvement failed.
    assert_eq!(l.store().len(), 1);

    // A singular critic: delta = 0 and a value feature that is never active.
    let mut l = learner(OffNacConfig {
        constants: LearningConstants {
            delta: 0.0,
            ..config.constants.clone()
        },
        ..config
    });
    // The failure is recorded, theta is held, and the episode's record is kept.
    let theta_before = l.theta().to_vec();
    let record = l.run_episode(&mut chain, &mut rng).unwrap();
    assert_eq!(record.iterations.len(), 1);
    assert_eq!(record.held_iterations(), 1);
    match &record.iterations[0] {
        Iteration::Held { block, failure } => {
            assert_eq!(*block, 0..7);
            assert!(matches!(
                failure.error,
                Some(LstdError::Singular { .. } | LstdError::IllConditioned { .. })
            ));
            assert!(!failure.message.is_empty());
        }
        other => panic!("expected a held iteration, got {other:?}"),
    }
    assert_eq!(record.theta, theta_before);
    assert_eq!(l.theta(), &theta_before[..]);
    assert_eq!(l.store().len(), 1);
    // The direct estimate reports the same failure as a typed error.
    assert!(matches!(
        l.natural_gradient(0..7),
        Err(NacError::Critic { iteration: 0, .. })
    ));
}

#[test]
fn invalid_recorded_trajectories() {
    let policy = LinearSoftmax::new(2, 2).unwrap();
    let encodings = [1.0, 0.0, 0.0, 1.0];
    let values = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0];
    let good = RecordedTrajectory {
        episode: 3,
        behaviour_theta: &[0.0, 0.0],
        sigma: 0.0,
        encodings: &encodings,
        actions: &[0, 1],
        behaviour_log_probabilities: None,
        value_features: &values,
        rewards: &[0.0, -1.0],
        info: None,
        end: EpisodeEnd::Terminal,
    };
    let t = Trajectory::from_recorded(&good, &policy).unwrap();
    assert_eq!(t.len(), 2);
    assert!((t.behaviour_log_probabilities()[0] - 0.5f64.ln()).abs() < 1e-15);
    assert_eq!(t.start_weights(), &[1.0, 0.0]);

    let shape = |r: RecordedTrajectory<'_>| {
        matches!(
            Trajectory::from_recorded(&r, &policy),
            Err(NacError::TrajectoryShape { .. })
        )
    };
    assert!(shape(RecordedTrajectory {
        actions: &[0],
        ..good
    }));
    assert!(shape(RecordedTrajectory {
        value_features: &values[..4],
        ..good
    }));
    assert!(shape(RecordedTrajectory {
        behaviour_theta: &[0.0],
        ..good
    }));
    assert!(shape(RecordedTrajectory {
        rewards: &[],
        encodings: &[],
        actions: &[],
        value_features: &values[..2],
        ..good
    }));
    assert!(shape(RecordedTrajectory {
        info: Some(&[StepInfo::default()]),
        ..good
    }));
    assert!(matches!(
        Trajectory::from_recorded(
            &RecordedTrajectory {
                behaviour_log_probabilities: Some(&[-0.1, f64::NEG_INFINITY]),
                ..good
            },
            &policy
        ),
        Err(NacError::ZeroBehaviourProbability {
            episode: 3,
            step: 1,
            action,
        }) if action == "1"
    ));
    assert!(matches!(
        Trajectory::from_recorded(
            &RecordedTrajectory {
                behaviour_log_probabilities: Some(&[0.5, -0.1]),
                ..good
            },
            &policy
        ),
        Err(NacError::InvalidLogProbability { step: 0, .. })
    ));
    assert!(matches!(
        Trajectory::from_recorded(
            &RecordedTrajectory {
                actions: &[0, 2],
                ..good
            },
            &policy
        ),
        Err(NacError::InvalidAction { step: 1, .. })
    ));
    assert!(matches!(
        Trajectory::from_recorded(
            &RecordedTrajectory {
                rewards: &[0.0, f64::NAN],
                ..good
            },
            &policy
        ),
        Err(NacError::NonFiniteReward { step: 1, .. })
    ));
    assert!(matches!(
        Trajectory::from_recorded(
            &RecordedTrajectory {
                sigma: -1.0,
                ..good
            },
            &policy
        ),
        Err(NacError::InvalidRecordedSigma { .. })
    ));
    assert!(matches!(
        Trajectory::from_recorded(
            &RecordedTrajectory {
                encodings: &[1.0, f64::NAN, 0.0, 1.0],
                ..good
            },
            &policy
        ),
        Err(NacError::NonFiniteFeature {
            step: 0,
            what: "encoding",
            ..
        })
    ));
}
