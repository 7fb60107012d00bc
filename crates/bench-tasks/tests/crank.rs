//! The crank task's rules: passes, crashes, continuation, stuck, start states, determinism,
//! errors.

use bench_tasks::{
    CrankConfig, CrankCourse, CrankTask, EpisodeEnd, Point, StartDistribution, StartPose,
    TaskError, WallRule,
};
use cpg_snake::{Snake, SnakeError};
use rand::SeedableRng;
use std::f64::consts::FRAC_PI_2;

fn fixed(x: f64, y: f64, heading: f64) -> StartDistribution {
    StartDistribution::Fixed(StartPose {
        head: Point::new(x, y),
        heading,
        lambda: 0.0,
    })
}

#[test]
fn a_pass_restarts_the_course_so_that_two_passes_count() {
    // Start 0.6 m below the exit in the last straight, heading up: omega0 alone passes.
    let config = CrankConfig {
        start: fixed(6.0, 7.4, FRAC_PI_2),
        episode_length: 3000,
        ..Default::default()
    };
    let mut task = CrankTask::new(config, 1).unwrap();
    task.begin_episode().unwrap();
    let mut pass_steps = Vec::new();
    for _ in 0..3000 {
        let out = task.step(0).unwrap();
        assert!(!out.contact, "contact at step {}", out.episode_step);
        if out.passed {
            pass_steps.push(out.episode_step);
            // Put back at the start state, inside the course, below the exit.
            let h = task.snake().head();
            assert!(
                (h.x - 6.0).abs() < 1e-6 && (h.y - 7.4).abs() < 1e-6,
                "{h:?}"
            );
            assert_eq!(out.reward, 0.0);
        }
        if out.end.is_some() {
            assert_eq!(out.end, Some(EpisodeEnd::Length));
            break;
        }
    }
    assert_eq!(task.passes(), pass_steps.len() as u64);
    assert!(pass_steps.len() >= 2, "passes at {pass_steps:?}");
    // 0.6 m at about 1.1 mm per step: 400-900 steps each.
    assert!((300..1000).contains(&pass_steps[0]), "{pass_steps:?}");
}

#[test]
fn running_into_a_wall_gives_minus_one_and_ends_the_episode() {
    // Straight at the first diagonal wall from just below it.
    let config = CrankConfig {
        start: fixed(0.0, 1.6, FRAC_PI_2),
        ..Default::default()
    };
    let mut task = CrankTask::new(config, 2).unwrap();
    assert!(task.begin_episode().unwrap().from_start);
    let mut last = None;
    for _ in 0..3000 {
        let out = task.step(0).unwrap();
        if out.end.is_some() {
            last = Some(out);
            break;
        }
        assert_eq!(out.reward, 0.0);
    }
    let out = last.expect("no crash");
    assert_eq!(out.end, Some(EpisodeEnd::Crash));
    assert!(out.contact && out.stuck && out.reward == -1.0);
    assert!(
        out.episode_step < 2000,
        "crash after {} steps",
        out.episode_step
    );
    assert_eq!(
        task.step(0).unwrap_err(),
        TaskError::EpisodeOver {
            episode_step: out.episode_step
        }
    );
    // A crash counts as stuck: the next episode starts from a start state.
    assert!(task.begin_episode().unwrap().from_start);
    assert!((task.snake().head().y - 1.6).abs() < 1e-6);
}

#[test]
fn turning_round_and_leaving_through_the_entry_hits_the_back_wall() {
    let config = CrankConfig {
        start: fixed(0.0, -2.0, -FRAC_PI_2),
        ..Default::default()
    };
    let mut task = CrankTask::new(config, 3).unwrap();
    task.begin_episode().unwrap();
    let end = (0..3000).find_map(|_| task.step(0).unwrap().end);
    assert_eq!(end, Some(EpisodeEnd::Crash));
    assert!(task.snake().head().y > bench_tasks::BACK_WALL_Y - 0.1);
}

#[test]
fn an_episode_that_moved_on_is_continued_and_a_stalled_one_restarts() {
    // Never turning, the robot covers about 3.3 m in 3000 steps and reaches the first
    // diagonal wall only after about 3800: the first episode ends by its length, not stuck.
    let mut task = CrankTask::new(CrankConfig::default(), 4).unwrap();
    task.begin_episode().unwrap();
    let mut out = None;
    for _ in 0..3000 {
        out = Some(task.step(0).unwrap());
    }
    let out = out.unwrap();
    assert_eq!(out.end, Some(EpisodeEnd::Length));
    assert!(!out.stuck);
    let head = task.snake().head();
    let lambda = task.observation().lambda;
    let begin = task.begin_episode().unwrap();
    assert!(!begin.from_start);
    assert_eq!(task.snake().head(), head);
    assert_eq!(begin.observation.lambda, lambda);

    // With walls that only deflect, a robot pushing against the back wall makes no progress:
    // stuck by the progress rule, and the next episode starts from a start state.
    let config = CrankConfig {
        start: fixed(0.0, -2.2, -FRAC_PI_2),
        wall_rule: WallRule::Continue,
        ..Default::default()
    };
    let mut task = CrankTask::new(config, 5).unwrap();
    task.begin_episode().unwrap();
    let mut contacts = 0;
    let mut last = None;
    for _ in 0..3000 {
        let out = task.step(0).unwrap();
        if out.contact {
            contacts += 1;
            assert_eq!(out.reward, -1.0);
        }
        last = Some(out);
    }
    let last = last.unwrap();
    assert!(contacts > 100, "{contacts} contact steps");
    assert_eq!(last.end, Some(EpisodeEnd::Length));
    assert!(last.stuck);
    assert_eq!(task.last_episode_stuck(), Some(true));
    assert!(task.begin_episode().unwrap().from_start);
}

#[test]
fn start_states_follow_the_paper_and_touch_no_wall() {
    let course = CrankCourse::new();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let (mut low, mut side) = (0, 0);
    for _ in 0..200 {
        let p = StartDistribution::FirstStraight.sample(&mut rng);
        assert!(p.head.x.abs() <= 0.4 && p.head.y == -1.37 && p.heading == FRAC_PI_2);
        let p = StartDistribution::TwoSections.sample(&mut rng);
        if p.heading == FRAC_PI_2 {
            assert!(p.head.x.abs() <= 0.2 && p.head.y == -1.13);
            low += 1;
        } else {
            assert!(p.heading == 0.0 && p.head.x == 4.12 && (2.8..=3.2).contains(&p.head.y));
            side += 1;
        }
    }
    // Both branches of experiment 4.3 are drawn (each has probability 1/2; 200 draws).
    assert!(low > 50 && side > 50, "{low} / {side}");
    // The extreme start poses touch no wall.
    for p in [
        StartPose {
            head: Point::new(-0.4, -1.37),
            heading: FRAC_PI_2,
            lambda: 0.0,
        },
        StartPose {
            head: Point::new(0.4, -1.37),
            heading: FRAC_PI_2,
            lambda: 0.0,
        },
        StartPose {
            head: Point::new(0.2, -1.13),
            heading: FRAC_PI_2,
            lambda: 0.0,
        },
        StartPose {
            head: Point::new(4.12, 2.8),
            heading: 0.0,
            lambda: 0.0,
        },
        StartPose {
            head: Point::new(4.12, 3.2),
            heading: 0.0,
            lambda: 0.0,
        },
    ] {
        let s = Snake::new(Default::default(), course.walls(), p).unwrap();
        assert!(!s.in_contact(), "{p:?}");
    }
}

#[test]
fn same_seed_same_actions_same_bits_and_snapshots_replay() {
    let actions = |t: usize| usize::from(t % 900 < 6);
    let run = |seed: u64, n: usize| {
        let mut task = CrankTask::new(CrankConfig::experiment_4_3(), seed).unwrap();
        let mut outs = Vec::new();
        task.begin_episode().unwrap();
        for t in 0..n {
            let o = task.step(actions(t)).unwrap();
            outs.push((
                o.observation.d.to_bits(),
                o.observation.nu.to_bits(),
                o.reward.to_bits(),
                o.passed,
            ));
            if o.end.is_some() {
                task.begin_episode().unwrap();
            }
        }
        (task, outs)
    };
    let (_, a) = run(11, 4000);
    let (_, b) = run(11, 4000);
    assert_eq!(a, b);
    let (mut task, first) = run(11, 1500);
    let snap = task.snapshot();
    let tail = |task: &mut CrankTask| {
        let mut v = Vec::new();
        for t in 1500..4000 {
            let o = task.step(actions(t)).unwrap();
            v.push((
                o.observation.d.to_bits(),
                o.observation.nu.to_bits(),
                o.reward.to_bits(),
                o.passed,
            ));
            if o.end.is_some() {
                task.begin_episode().unwrap();
            }
        }
        v
    };
    let t1 = tail(&mut task);
    task.restore(&snap).unwrap();
    let t2 = tail(&mut task);
    assert_eq!(t1, t2);
    assert_eq!([first, t1].concat(), a);
}

#[test]
fn every_bad_input_gets_its_error() {
    let mut task = CrankTask::new(CrankConfig::default(), 0).unwrap();
    assert_eq!(task.step(0).unwrap_err(), TaskError::NoEpisode);
    task.begin_episode().unwrap();
    task.step(0).unwrap();
    assert_eq!(
        task.step(7).unwrap_err(),
        TaskError::Snake(SnakeError::InvalidAction { step: 1, action: 7 })
    );
    let bad = |c: CrankConfig| CrankTask::new(c, 0).unwrap_err();
    assert!(matches!(
        bad(CrankConfig {
            episode_length: 0,
            ..Default::default()
        }),
        TaskError::InvalidConfig {
            name: "episode_length",
            ..
        }
    ));
    assert!(matches!(
        bad(CrankConfig {
            stuck_window: 0,
            ..Default::default()
        }),
        TaskError::InvalidConfig {
            name: "stuck_window",
            ..
        }
    ));
    assert!(matches!(
        bad(CrankConfig {
            stuck_min_progress: f64::NAN,
            ..Default::default()
        }),
        TaskError::InvalidConfig { .. }
    ));
    assert!(matches!(
        bad(CrankConfig {
            start: fixed(f64::NAN, 0.0, 0.0),
            ..Default::default()
        }),
        TaskError::InvalidConfig { name: "start", .. }
    ));
    let p = bench_tasks::SnakeParams {
        omega0: f64::NAN,
        ..Default::default()
    };
    assert!(matches!(
        bad(CrankConfig {
            snake: p,
            ..Default::default()
        }),
        TaskError::Snake(SnakeError::InvalidParameter { name: "omega0", .. })
    ));
    let other = CrankTask::new(CrankConfig::experiment_4_3(), 0).unwrap();
    match task.restore(&other.snapshot()) {
        Err(e @ TaskError::ForeignSnapshot { .. }) => {
            assert!(e.to_string().contains("its start is TwoSections"), "{e}");
        }
        other => panic!("{other:?}"),
    }
}
