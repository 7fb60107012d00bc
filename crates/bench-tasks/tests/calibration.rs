//! The calibration targets of `docs/simulator.md`, as seeded rollouts in the crank course.
//!
//! Each test runs ten rollouts with seeds 0..10 (the task's start state from the seed, the
//! controller's coin flips from seed + 1). The simulator is deterministic, so each count is a
//! fixed number for this build; the thresholds leave room for one or two rollouts to change
//! outcome under a legitimate change of floating-point order (another rapier patch release),
//! while still failing if a policy's behaviour changes in kind.

use bench_tasks::CrankConfig;
use bench_tasks::calibration::{
    NeverTurn, PaperPolicy, RolloutSummary, THETA_AFTER, THETA_BEFORE, WallAvoider, rollout,
};

fn ten<F: FnMut(u64) -> RolloutSummary>(f: F) -> Vec<RolloutSummary> {
    (0..10).map(f).collect()
}

#[test]
fn theta_after_passes_the_course() {
    // Paper, section 4.2 and figure 4: passes in about 13,000 steps. Measured: 9 of 10.
    let runs = ten(|s| {
        rollout(
            &CrankConfig::default(),
            s,
            &mut PaperPolicy { theta: THETA_AFTER },
            16_000,
            false,
        )
        .unwrap()
    });
    let passed: Vec<usize> = runs.iter().filter_map(|r| r.first_pass_step).collect();
    assert!(passed.len() >= 8, "{} of 10 passed: {runs:?}", passed.len());
    for &t in &passed {
        assert!((10_000..16_000).contains(&t), "pass after {t} steps");
    }
}

#[test]
fn theta_before_runs_into_the_first_diagonal_wall() {
    // Paper, figure 3a: straight up the first corridor into the diagonal wall near (0, 2.9).
    // That is 4.2 m of travel, about 3,800 steps at the calibrated 1.1 m per 1000-step cycle.
    let runs = ten(|s| {
        rollout(
            &CrankConfig::default(),
            s,
            &mut PaperPolicy {
                theta: THETA_BEFORE,
            },
            16_000,
            false,
        )
        .unwrap()
    });
    let early = runs
        .iter()
        .filter(|r| r.first_contact_step.is_some_and(|t| t <= 4_500))
        .count();
    assert!(
        early >= 8,
        "{early} of 10 hit a wall within 4500 steps: {runs:?}"
    );
    assert!(runs.iter().all(|r| r.passes == 0));
    // It hits the wall at the end of the first straight: progress 3.5-6 m of the 14.2.
    for r in &runs {
        assert!((3.5..6.0).contains(&r.max_progress), "{r:?}");
    }
}

#[test]
fn a_hand_written_wall_avoider_passes_and_a_never_turning_robot_does_not() {
    let avoid = ten(|s| {
        rollout(
            &CrankConfig::default(),
            s,
            &mut WallAvoider::default(),
            16_000,
            false,
        )
        .unwrap()
    });
    let passed = avoid.iter().filter(|r| r.first_pass_step.is_some()).count();
    assert!(passed >= 8, "avoider passed {passed} of 10");
    let never =
        ten(|s| rollout(&CrankConfig::default(), s, &mut NeverTurn, 16_000, false).unwrap());
    assert!(
        never
            .iter()
            .all(|r| r.passes == 0 && r.first_contact_step.is_some()),
        "{never:?}"
    );
}

#[test]
fn the_observer_sees_every_state_of_the_rollout_and_can_stop_it() {
    use bench_tasks::calibration::rollout_with;
    use std::ops::ControlFlow;
    let config = CrankConfig::default();
    let mut policy = PaperPolicy { theta: THETA_AFTER };
    let full = rollout(&config, 2, &mut policy, 1500, true).unwrap();
    let mut seen = Vec::new();
    let stopped = rollout_with(&config, 2, &mut policy, 1500, true, |v| {
        assert_eq!(v.action.is_some(), v.step > 0);
        seen.push((v.step, v.task.snake().head(), v.action));
        if v.step == 1000 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .unwrap();
    assert_eq!(seen.len(), 1001);
    assert_eq!(stopped.steps, 1000);
    assert_eq!(stopped.trace[..], full.trace[..1000]);
    for (k, (step, head, action)) in seen.iter().enumerate().skip(1) {
        assert_eq!(*step, k);
        assert_eq!(*head, full.trace[k - 1].head);
        assert_eq!(*action, Some(full.trace[k - 1].action));
    }
}
