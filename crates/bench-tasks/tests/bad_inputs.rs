//! The library edges: task settings the simulator cannot honour in f32, and policy
//! parameters that do not fit the policy, are typed errors of the crank task and of
//! `learning::evaluate`; nothing runs silently with a robot that cannot move or a theta read
//! in part. `docs/reliability.md` lists what was tried.

use bench_tasks::learning::evaluate;
use bench_tasks::{
    CrankConfig, CrankTask, Point, SnakeParams, StartDistribution, StartPose, TaskError,
};
use hier_policy::FlatCpgPolicy;
use off_nac_tests::seeded_config;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn settings_the_f32_physics_cannot_honour_are_refused() {
    let far = CrankConfig {
        start: StartDistribution::Fixed(StartPose {
            head: Point::new(1e10, 0.0),
            heading: 0.0,
            lambda: 0.0,
        }),
        ..CrankConfig::default()
    };
    let light = CrankConfig {
        snake: SnakeParams {
            link_mass: 1e-50,
            ..SnakeParams::default()
        },
        ..CrankConfig::default()
    };
    for config in [far, light] {
        let result =
            CrankTask::new(config.clone(), 0).and_then(|mut t| t.begin_episode().map(|_| ()));
        assert!(
            matches!(result, Err(TaskError::Snake(_))),
            "{config:?}: {result:?}"
        );
    }
}

#[test]
fn evaluate_refuses_a_theta_that_does_not_fit() {
    let policy = FlatCpgPolicy::four();
    let config = CrankConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    for theta in [vec![0.5, 0.5], vec![0.5; 5], vec![f64::NAN, 0.0, 0.0, 0.0]] {
        match evaluate(&policy, &theta, &config, 0, 2, 100, &mut rng) {
            Err(TaskError::InvalidTheta { .. }) => {}
            other => panic!("{theta:?}: {other:?}"),
        }
    }
    assert!(evaluate(&policy, &[0.5; 4], &config, 0, 2, 100, &mut rng).is_ok());
}

#[test]
fn a_foreign_snapshot_names_the_setting_that_differs() {
    let mut task = CrankTask::new(CrankConfig::default(), 0).unwrap();
    let other = CrankConfig {
        episode_length: 10,
        ..CrankConfig::default()
    };
    let other = CrankTask::new(other, 0).unwrap();
    let message = task.restore(&other.snapshot()).unwrap_err().to_string();
    assert!(message.contains("episode_length is 10"), "{message}");
}

fn wide() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -20.0f64..20.0,
        1 => (-300i32..=300).prop_map(|e| 10f64.powi(e)),
        1 => (-300i32..=300).prop_map(|e| -(10f64.powi(e))),
    ]
}

proptest! {
    #![proptest_config(seeded_config(24, 14))]

    /// Any finite theta: the test of the policy runs and counts passes and steps within its
    /// limits, or stops with a typed error.
    #[test]
    fn evaluation_of_any_finite_theta_is_sound(theta in proptest::collection::vec(wide(), 4)) {
        let policy = FlatCpgPolicy::four();
        let mut rng = ChaCha8Rng::seed_from_u64(14);
        if let Ok(e) = evaluate(&policy, &theta, &CrankConfig::default(), 0, 2, 200, &mut rng) {
            prop_assert!(e.steps <= 200);
            prop_assert!(e.passes <= 2);
        }
    }
}
