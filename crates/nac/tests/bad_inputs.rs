//! The library edges (issue 14): shapes and values a user may pass to nac's public API return
//! a typed error, never a panic or a silent NaN. `docs/reliability.md` lists what was tried.

use nac::{
    Environment, Learner, LinearSoftmax, NacError, OffNac, OffNacConfig, OnNac, OnNacConfig,
    Policy, RecordedTrajectory, Step, StepInfo, Trajectory, draw_behaviour,
};
use off_nac_tests::seeded_config;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A task whose observations have `len` numbers; episodes of 5 steps, reward 1.
struct Vectors {
    len: usize,
    t: usize,
}

impl Environment for Vectors {
    type Observation = Vec<f64>;
    type Action = usize;
    type Error = std::convert::Infallible;
    fn start<R: rand::Rng + ?Sized>(&mut self, _: &mut R) -> Result<Vec<f64>, Self::Error> {
        self.t = 0;
        Ok(vec![1.0; self.len])
    }
    fn resume(&mut self) -> Option<Vec<f64>> {
        None
    }
    fn step<R: rand::Rng + ?Sized>(
        &mut self,
        _: &usize,
        _: &mut R,
    ) -> Result<Step<Vec<f64>>, Self::Error> {
        self.t += 1;
        Ok(Step {
            observation: vec![1.0; self.len],
            reward: 1.0,
            terminal: self.t >= 5,
            truncated: false,
            info: StepInfo::default(),
        })
    }
}

fn off_nac(features: usize) -> OffNac<LinearSoftmax> {
    let policy = LinearSoftmax::new(2, features).unwrap();
    OffNac::new(
        policy,
        vec![0.0; features],
        OffNacConfig::default().validate().unwrap(),
    )
    .unwrap()
}

#[test]
fn softmax_shapes_it_cannot_have_are_refused() {
    for (actions, features) in [(0, 0), (1, 7), (0, 3), (2, 0), (usize::MAX, usize::MAX)] {
        match LinearSoftmax::new(actions, features) {
            Err(NacError::InvalidPolicyShape { .. }) => {}
            other => panic!("({actions}, {features}): {other:?}"),
        }
    }
    let p = LinearSoftmax::new(3, 2).unwrap();
    assert_eq!((p.action_count(), p.encoding_dim()), (3, 2));
}

#[test]
fn a_huge_capacity_keeps_every_trajectory() {
    let config = OffNacConfig {
        capacity: usize::MAX,
        ..OffNacConfig::default()
    };
    let policy = LinearSoftmax::new(2, 1).unwrap();
    let mut learner = OffNac::new(policy, vec![0.0], config.validate().unwrap()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let mut env = Vectors { len: 1, t: 0 };
    for _ in 0..3 {
        learner.run_episode(&mut env, &mut rng).unwrap();
    }
    assert!(learner.theta().iter().all(|t| t.is_finite()));
}

#[test]
fn a_short_observation_is_an_error_not_a_slice_panic() {
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    match off_nac(3).run_episode(&mut Vectors { len: 2, t: 0 }, &mut rng) {
        Err(e @ NacError::InvalidObservation { step: 0, .. }) => {
            assert!(e.to_string().contains("2 numbers"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    let policy = LinearSoftmax::new(2, 3).unwrap();
    let mut on = OnNac::new(
        policy,
        vec![0.0; 3],
        OnNacConfig::default().validate().unwrap(),
    )
    .unwrap();
    assert!(matches!(
        on.run_episode(&mut Vectors { len: 1, t: 0 }, &mut rng),
        Err(NacError::InvalidObservation { .. })
    ));
}

fn recorded_for(features: usize) -> Trajectory {
    let policy = LinearSoftmax::new(2, features).unwrap();
    let encodings = vec![1.0; 2 * features];
    let value_features = vec![1.0; 3 * features];
    let theta = vec![0.0; features];
    let recorded = RecordedTrajectory {
        episode: 0,
        behaviour_theta: &theta,
        sigma: 0.0,
        encodings: &encodings,
        actions: &[0, 1],
        behaviour_log_probabilities: None,
        value_features: &value_features,
        rewards: &[1.0, 1.0],
        info: None,
        end: nac::EpisodeEnd::Truncated,
    };
    Trajectory::from_recorded(&recorded, &policy).unwrap()
}

#[test]
fn a_trajectory_of_another_policy_is_refused_when_pushed() {
    for (recorded, learner) in [(3, 1), (1, 3)] {
        let mut off = off_nac(learner);
        match off.push_trajectory(recorded_for(recorded)) {
            Err(NacError::ForeignTrajectory {
                what,
                expected,
                found,
            }) => {
                assert_eq!(what, "encoding dimension");
                assert_eq!((expected, found), (learner, recorded));
            }
            other => panic!("{recorded} into {learner}: {other:?}"),
        }
        // Nothing was stored: the gradient has no data.
        assert!(matches!(
            off.natural_gradient(0..learner),
            Err(NacError::NoTrajectories)
        ));
    }
    let mut off = off_nac(2);
    off.push_trajectory(recorded_for(2)).unwrap();
    assert!(off.natural_gradient(0..2).is_ok());
}

#[test]
fn behaviour_draws_check_lengths_and_values() {
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    for (theta, sigma, xi_len) in [
        (vec![1.0, 2.0], 1.0, 3),
        (vec![1.0, 2.0], 0.0, 3),
        (vec![1.0, 2.0], 1.0, 1),
        (vec![1.0, 2.0], f64::NAN, 2),
        (vec![1.0, 2.0], f64::INFINITY, 2),
        (vec![1.0, 2.0], -1.0, 2),
        (vec![f64::NAN, 2.0], 0.5, 2),
        (vec![f64::INFINITY, 2.0], 0.0, 2),
    ] {
        let mut xi = vec![9.0; xi_len];
        match draw_behaviour(&theta, sigma, &mut rng, &mut xi) {
            Err(NacError::InvalidBehaviourDraw { .. }) => {}
            other => panic!("{theta:?}, {sigma}, {xi_len}: {other:?}"),
        }
        assert!(xi.iter().all(|&x| x == 9.0), "xi changed on refusal");
    }
}

#[test]
fn checked_policy_calls_refuse_wrong_shapes() {
    let p = LinearSoftmax::new(3, 2).unwrap();
    let theta = [0.1, 0.2, 0.3, 0.4];
    let x = [1.0, -1.0];
    assert!(p.checked_log_probability(&theta, &x, &2).is_ok());
    for (theta, x, action) in [
        (&theta[..2], &x[..], 0),
        (&theta[..], &x[..1], 0),
        (&theta[..], &x[..], 3),
    ] {
        assert!(matches!(
            p.checked_log_probability(theta, x, &action),
            Err(NacError::PolicyCall { .. } | NacError::PolicyAction { .. })
        ));
    }
    assert!(matches!(
        p.checked_log_probability(&[f64::NAN, 0.0, 0.0, 0.0], &x, &0),
        Err(NacError::NonFiniteTheta { index: 0, .. })
    ));
    let mut out = [0.0; 2];
    assert!(matches!(
        p.checked_compatible_features(&theta, &x, &0, 0..3, &mut out),
        Err(NacError::PolicyCall { .. })
    ));
    assert!(matches!(
        p.checked_compatible_features(&theta, &x, &0, 2..9, &mut out),
        Err(NacError::InvalidBlock { .. })
    ));
}

/// Finite numbers from the whole range of f64.
fn wide() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -3.0f64..3.0,
        1 => (-300i32..=308).prop_map(|e| 10f64.powi(e)),
        1 => (-300i32..=308).prop_map(|e| -(10f64.powi(e))),
        1 => Just(0.0),
    ]
}

proptest! {
    #![proptest_config(seeded_config(300, 14))]

    /// Any finite theta and encoding: the checked log-probability is a number <= 0 (or -inf)
    /// or a typed error; the compatible features are finite or refused.
    #[test]
    fn softmax_values_are_log_probabilities_or_errors(
        theta in proptest::collection::vec(wide(), 4),
        x in proptest::collection::vec(wide(), 2),
        action in 0usize..3,
    ) {
        let p = LinearSoftmax::new(3, 2).unwrap();
        if let Ok(v) = p.checked_log_probability(&theta, &x, &action) {
            prop_assert!(!v.is_nan() && v <= 0.0, "log pi = {v}");
        }
        let mut out = [0.0; 4];
        if let Ok(v) = p.checked_compatible_features(&theta, &x, &action, 0..4, &mut out) {
            prop_assert!(!v.is_nan() && v <= 0.0);
            prop_assert!(out.iter().all(|f| f.is_finite()));
        }
    }

    /// Any theta and sigma: Xi is finite or the draw is refused.
    #[test]
    fn behaviour_parameters_are_finite_or_refused(
        theta in proptest::collection::vec(wide(), 1..4),
        sigma in prop_oneof![wide(), Just(f64::NAN), Just(f64::INFINITY)],
        seed in any::<u64>(),
    ) {
        let mut xi = vec![0.0; theta.len()];
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        if draw_behaviour(&theta, sigma, &mut rng, &mut xi).is_ok() {
            prop_assert!(xi.iter().all(|x| x.is_finite()), "{xi:?}");
        }
    }
}
