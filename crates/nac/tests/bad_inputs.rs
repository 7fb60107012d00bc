//! The library edges: shapes and values a user may pass to nac's public API return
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

#[test]
fn a_long_observation_is_refused_not_cut() {
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    match off_nac(3).run_episode(&mut Vectors { len: 5, t: 0 }, &mut rng) {
        Err(e @ NacError::InvalidObservation { step: 0, .. }) => {
            assert!(e.to_string().contains("5 numbers"), "{e}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn recorded_trajectories_refuse_a_nan_behaviour_theta_and_sigma() {
    let policy = LinearSoftmax::new(2, 1).unwrap();
    let good = RecordedTrajectory {
        episode: 4,
        behaviour_theta: &[0.5],
        sigma: 0.1,
        encodings: &[1.0, 1.0],
        actions: &[0, 1],
        behaviour_log_probabilities: None,
        value_features: &[1.0, 1.0, 1.0],
        rewards: &[0.0, 1.0],
        info: None,
        end: nac::EpisodeEnd::Truncated,
    };
    assert!(Trajectory::from_recorded(&good, &policy).is_ok());
    let nan_theta = RecordedTrajectory {
        behaviour_theta: &[f64::NAN],
        ..good
    };
    assert!(matches!(
        Trajectory::from_recorded(&nan_theta, &policy),
        Err(NacError::NonFiniteTheta { index: 0, .. })
    ));
    let nan_sigma = RecordedTrajectory {
        sigma: f64::NAN,
        ..good
    };
    match Trajectory::from_recorded(&nan_sigma, &policy) {
        Err(e @ NacError::InvalidRecordedSigma { episode: 4, .. }) => {
            assert!(e.to_string().contains("recorded trajectory"), "{e}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn checked_sampling_refuses_what_the_unchecked_one_cannot_see() {
    let softmax = LinearSoftmax::new(3, 2).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    let x = [1.0, -1.0];
    assert!(matches!(
        softmax.checked_sample(&[f64::NAN, 0.0, 0.0, 0.0], &x, &mut rng),
        Err(NacError::NonFiniteTheta { index: 0, .. })
    ));
    assert!(matches!(
        softmax.checked_sample(&[0.0; 3], &x, &mut rng),
        Err(NacError::PolicyCall { .. })
    ));
    assert!(matches!(
        softmax.checked_sample(&[0.0; 4], &[1.0], &mut rng),
        Err(NacError::PolicyCall { .. })
    ));
    let a = softmax
        .checked_sample(&[0.1, 0.2, 0.3, 0.4], &x, &mut rng)
        .unwrap();
    assert!(a < 3);
    let gaussian = nac::LinearGaussian::new(2, 2).unwrap();
    let theta = gaussian.initial_theta(0.5).unwrap();
    let draw = gaussian.checked_sample(&theta, &x, &mut rng).unwrap();
    assert_eq!(draw.len(), 2);
    assert!(matches!(
        gaussian.checked_sample(&theta[..5], &x, &mut rng),
        Err(NacError::PolicyCall { .. })
    ));
}

#[test]
fn gaussian_calls_check_the_action_and_allow_densities_above_one() {
    let gaussian = nac::LinearGaussian::new(2, 1).unwrap();
    let narrow = gaussian.initial_theta(1e-3).unwrap();
    let x = [1.0];
    // A density of width 1e-3 exceeds one at its mean: log pi > 0 is a valid value here.
    let at_mean = gaussian
        .checked_log_probability(&narrow, &x, &vec![0.0, 0.0])
        .unwrap();
    assert!(at_mean > 0.0, "{at_mean}");
    for bad in [
        vec![0.0],
        vec![0.0, 0.0, 0.0],
        vec![0.0, f64::NAN],
        vec![f64::INFINITY, 0.0],
    ] {
        assert!(matches!(
            gaussian.checked_log_probability(&narrow, &x, &bad),
            Err(NacError::PolicyAction { .. })
        ));
    }
    assert!(matches!(
        nac::LinearGaussian::new(0, 3),
        Err(NacError::InvalidPolicyShape { .. })
    ));
    assert!(matches!(
        nac::LinearGaussian::new(2, usize::MAX),
        Err(NacError::InvalidPolicyShape { .. })
    ));
    for std in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e-320] {
        assert!(
            gaussian.initial_theta(std).is_err() || std == 1e-320,
            "{std}"
        );
    }
}

#[test]
fn the_checked_batch_refuses_every_wrong_length_and_agrees_with_the_steps() {
    let p = LinearSoftmax::new(3, 2).unwrap();
    let theta = [0.3, -0.2, 0.1, 0.5];
    let encodings = [1.0, 0.5, -1.0, 2.0];
    let actions = [0usize, 2];
    let mut features = vec![0.0; 8];
    let mut log_p = vec![0.0; 2];
    p.checked_compatible_features_batch(
        &theta,
        &encodings,
        &actions,
        0..4,
        &mut features,
        &mut log_p,
    )
    .unwrap();
    for t in 0..2 {
        let mut one = vec![0.0; 4];
        let l = p
            .checked_compatible_features(
                &theta,
                &encodings[2 * t..2 * t + 2],
                &actions[t],
                0..4,
                &mut one,
            )
            .unwrap();
        assert_eq!(l, log_p[t]);
        assert_eq!(one, features[4 * t..4 * t + 4]);
    }
    let call = |enc: &[f64], acts: &[usize], block: std::ops::Range<usize>, f: usize, l: usize| {
        p.checked_compatible_features_batch(
            &theta,
            enc,
            acts,
            block,
            &mut vec![0.0; f],
            &mut vec![0.0; l],
        )
    };
    assert!(matches!(
        call(&encodings[..3], &actions, 0..4, 8, 2),
        Err(NacError::PolicyCall { .. })
    ));
    assert!(matches!(
        call(&encodings, &actions, 0..4, 7, 2),
        Err(NacError::PolicyCall { .. })
    ));
    assert!(matches!(
        call(&encodings, &actions, 0..4, 8, 3),
        Err(NacError::PolicyCall { .. })
    ));
    assert!(matches!(
        call(&encodings, &[0, 3], 0..4, 8, 2),
        Err(NacError::PolicyAction { .. })
    ));
    assert!(matches!(
        call(&encodings, &actions, 2..9, 14, 2),
        Err(NacError::InvalidBlock { .. })
    ));
    assert!(matches!(
        call(&[1.0, f64::NAN, 0.0, 0.0], &actions, 0..4, 8, 2),
        Err(NacError::NonFiniteFeature { .. })
    ));
}

#[test]
fn wrappers_and_bounds_refuse_what_cannot_work() {
    use nac::{Bounds, ClippedActions, RunningNormaliser};
    assert!(matches!(
        Bounds::new(vec![0.0], vec![0.0]),
        Err(NacError::InvalidFeatures { what: "bounds", .. })
    ));
    assert!(ClippedActions::new(Vectors { len: 1, t: 0 }, vec![0.0, 1.0], vec![1.0]).is_err());
    let mut n = RunningNormaliser::new(2, 3.0).unwrap();
    assert!(n.restore(2.0, &[0.0], &[1.0, 1.0]).is_err());
    assert!(n.restore(2.5, &[0.0, 0.0], &[1.0, 1.0]).is_err());
    assert!(n.restore(2.0, &[0.0, f64::NAN], &[1.0, 1.0]).is_err());
    assert!(n.restore(2.0, &[0.0, 0.0], &[1.0, -1.0]).is_err());
    n.restore(4.0, &[1.0, -1.0], &[4.0, 1.0]).unwrap();
    assert_eq!(
        (n.count(), n.mean(), n.variance()),
        (4.0, &[1.0, -1.0][..], vec![4.0, 1.0])
    );
}

proptest! {
    #![proptest_config(seeded_config(200, 17))]

    /// Any finite observation, inside the box or far outside it: every feature map gives
    /// finite features (outside points are read at the box's boundary), and every bad box
    /// is an error, never a panic.
    #[test]
    fn feature_maps_are_finite_on_the_whole_f64_range(
        low in wide(),
        width in wide(),
        x in proptest::collection::vec(wide(), 2),
    ) {
        use nac::{Bounds, FeatureMap, FourierBasis, LinearBasis, RadialBasis, TileCoding};
        let high = low + width.abs();
        match Bounds::new(vec![low, low], vec![high, high]) {
            Err(NacError::InvalidFeatures { .. }) => {}
            Err(other) => prop_assert!(false, "{other:?}"),
            Ok(bounds) => {
                let maps: Vec<Box<dyn FeatureMap>> = vec![
                    Box::new(LinearBasis::new(bounds.clone())),
                    Box::new(FourierBasis::new(bounds.clone(), 3).unwrap()),
                    Box::new(FourierBasis::uncoupled(bounds.clone(), 3).unwrap()),
                    Box::new(RadialBasis::grid(bounds.clone(), 3, 0.3).unwrap()),
                    Box::new(TileCoding::new(bounds, 4, 3).unwrap()),
                ];
                for map in maps {
                    let mut out = vec![f64::NAN; map.output_dim()];
                    map.features(&x, &mut out);
                    prop_assert!(out.iter().all(|v| v.is_finite()), "{out:?}");
                }
            }
        }
    }
}
