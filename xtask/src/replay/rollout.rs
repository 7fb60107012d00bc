//! The rollout a replay shows: every state of one seeded rollout of a policy (the links, the
//! sensor ray, the observation, the impulses and the events), from the same rollout the
//! calibration and figures 3 and 4 use (`bench_tasks::calibration::rollout_with`).

use std::ops::ControlFlow;

use anyhow::{Result, bail};
use bench_tasks::CrankConfig;
use bench_tasks::calibration::{Controller, RolloutStep, rollout_with};
use bench_tasks::experiments::PolicyForm;
use bench_tasks::learning::to_policy_observation;
use cpg_snake::{LinkPose, Observation, Point};
use hier_policy::cpg::impulse_probability;
use hier_policy::{FlatCpgPolicy, HierarchicalCpgPolicy};
use nac::Policy;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// A policy of one of the paper's three forms with its parameters, checked to fit.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayPolicy {
    form: PolicyForm,
    theta: Vec<f64>,
}

/// The number of parameters of a policy form.
pub fn parameter_count(form: PolicyForm) -> usize {
    match form {
        PolicyForm::Flat4 => FlatCpgPolicy::four().parameter_dim(),
        PolicyForm::Flat32 => FlatCpgPolicy::thirty_two().parameter_dim(),
        PolicyForm::Hierarchical => HierarchicalCpgPolicy::new().parameter_dim(),
    }
}

impl ReplayPolicy {
    /// `theta` for `form`: the right number of finite parameters, or an error saying which.
    pub fn new(form: PolicyForm, theta: Vec<f64>) -> Result<Self> {
        let want = parameter_count(form);
        if theta.len() != want {
            bail!(
                "the {form:?} policy has {want} parameters, got {}",
                theta.len()
            );
        }
        if let Some(i) = theta.iter().position(|x| !x.is_finite()) {
            bail!("theta_{} = {} is not a finite number", i + 1, theta[i]);
        }
        Ok(Self { form, theta })
    }

    /// A theta given on the command line; its length says the form: 4 (eq. 30), 32 (eq. 33)
    /// or 62 (the binary tree of height 5, eq. 31).
    pub fn from_theta(theta: Vec<f64>) -> Result<Self> {
        let forms = [
            PolicyForm::Flat4,
            PolicyForm::Flat32,
            PolicyForm::Hierarchical,
        ];
        match forms.iter().find(|f| parameter_count(**f) == theta.len()) {
            Some(&form) => Self::new(form, theta),
            None => bail!(
                "a theta has 4 (eq. 30), 32 (eq. 33) or 62 (the tree of eq. 31) parameters, \
                 got {}",
                theta.len()
            ),
        }
    }

    /// The form.
    pub fn form(&self) -> PolicyForm {
        self.form
    }

    /// The parameters.
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// Psi^0 at `observation` (eq. 30, 33 or 31).
    fn psi0(&self, observation: &Observation) -> f64 {
        let o = to_policy_observation(observation);
        match self.form {
            PolicyForm::Flat4 => FlatCpgPolicy::four().psi0(&self.theta, &o),
            PolicyForm::Flat32 => FlatCpgPolicy::thirty_two().psi0(&self.theta, &o),
            PolicyForm::Hierarchical => HierarchicalCpgPolicy::new().psi0(&self.theta, &o),
        }
    }
}

impl Controller for ReplayPolicy {
    /// Eq. 28-29: an impulse with probability p, drawn as `calibration::PaperPolicy` draws it,
    /// so that the four-parameter form gives the very rollout of figures 3 and 4.
    fn act(&mut self, obs: &Observation, rng: &mut ChaCha8Rng) -> usize {
        usize::from(rng.random::<f64>() < impulse_probability(self.psi0(obs), obs.lambda))
    }
}

/// One state of the rollout: after `k` control steps for the `k`-th frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// The links, head first.
    pub links: Vec<LinkPose>,
    /// The sensor point (the head's centre projected onto the body axis).
    pub sensor_point: Point,
    /// The nearest point of the nearest wall.
    pub wall_point: Point,
    /// The observation (Lambda, d, nu) the policy sees in this state.
    pub observation: Observation,
    /// Whether the policy sent an impulse from this state (the action of the next step).
    pub impulse: bool,
    /// Whether a link touches a wall in this state.
    pub contact: bool,
    /// Whether the step into this state crossed the exit (the robot is back at a start state).
    pub passed: bool,
}

impl Frame {
    /// The centre of the head link.
    pub fn head(&self) -> Point {
        self.links[0].centre
    }
}

/// Why a rollout ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// It ran its steps.
    Steps,
    /// A wall contact ended it (the paper's episode rule).
    Contact,
    /// It passed the exit as often as asked; the last frame is the one before the last pass.
    Passes,
}

/// Every state of one rollout.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// Frames 0 (the start state) to the last state.
    pub frames: Vec<Frame>,
    /// The step (1-based) of the first wall contact.
    pub first_contact_step: Option<usize>,
    /// The step (1-based) of the first pass.
    pub first_pass_step: Option<usize>,
    /// Passes.
    pub passes: usize,
    /// Why it ended.
    pub stop: Stop,
}

impl Recording {
    /// Steps shown: the index of the last frame.
    pub fn steps(&self) -> usize {
        self.frames.len() - 1
    }

    /// The head after `step` steps, or an error past the end.
    pub fn head_at(&self, step: usize) -> Result<Point> {
        match self.frames.get(step) {
            Some(f) => Ok(f.head()),
            None => bail!(
                "step {step} is past the end of the rollout ({} steps, {})",
                self.steps(),
                match self.stop {
                    Stop::Steps => "all steps run",
                    Stop::Contact => "stopped at a wall contact",
                    Stop::Passes => "stopped at the exit",
                }
            ),
        }
    }
}

/// Rolls `policy` out on `config`'s course from the start state of `seed` for at most
/// `max_steps` steps, until a wall contact or the `passes`-th pass, keeping every state.
pub fn record(
    config: &CrankConfig,
    seed: u64,
    policy: &ReplayPolicy,
    max_steps: usize,
    passes: usize,
) -> Result<Recording> {
    if max_steps == 0 {
        bail!("a replay needs at least one step (--steps 0)");
    }
    if passes == 0 {
        bail!("--passes must be at least 1");
    }
    let mut frames: Vec<Frame> = Vec::with_capacity(max_steps + 1);
    let mut passed = 0;
    let mut stop = Stop::Steps;
    let mut controller = policy.clone();
    let summary = rollout_with(
        config,
        seed,
        &mut controller,
        max_steps,
        false,
        |view: &RolloutStep<'_>| {
            if let (Some(action), Some(last)) = (view.action, frames.last_mut()) {
                last.impulse = action == 1;
            }
            let outcome = view.outcome;
            let pass = outcome.is_some_and(|o| o.passed);
            if pass {
                passed += 1;
                if passed >= passes {
                    // The state after the pass is already the fresh start state; the replay
                    // ends on the state before it, with the head just below the exit.
                    stop = Stop::Passes;
                    return ControlFlow::Break(());
                }
            }
            let snake = view.task.snake();
            let sensor = snake.sensor();
            let contact = outcome.is_some_and(|o| o.contact);
            frames.push(Frame {
                links: snake.link_poses(),
                sensor_point: sensor.sensor_point,
                wall_point: sensor.nearest_wall_point,
                observation: snake.observe(),
                impulse: false,
                contact,
                passed: pass,
            });
            if contact && outcome.is_some_and(|o| o.end.is_some()) {
                stop = Stop::Contact;
            }
            ControlFlow::Continue(())
        },
    )?;
    Ok(Recording {
        frames,
        first_contact_step: summary.first_contact_step,
        first_pass_step: summary.first_pass_step,
        passes: summary.passes as usize,
        stop,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use bench_tasks::calibration::{PaperPolicy, rollout};
    use hier_policy::{THETA_AFTER, THETA_BEFORE};

    #[test]
    fn heads_are_those_of_the_calibration_rollout_of_the_paper_policy() {
        // The trace of figures 3 and 4 is the reference: the replay's controller must draw
        // the very same impulses, so every head agrees bit for bit.
        let config = CrankConfig::default();
        let steps = 2500;
        let reference = rollout(
            &config,
            3,
            &mut PaperPolicy { theta: THETA_AFTER },
            steps,
            true,
        )
        .unwrap();
        let policy = ReplayPolicy::new(PolicyForm::Flat4, THETA_AFTER.to_vec()).unwrap();
        let rec = record(&config, 3, &policy, steps, 1).unwrap();
        assert_eq!(rec.steps(), reference.trace.len());
        for (k, row) in reference.trace.iter().enumerate() {
            assert_eq!(rec.frames[k + 1].head(), row.head, "step {}", k + 1);
            assert_eq!(rec.frames[k].observation, row.observation, "step {}", k + 1);
            assert_eq!(rec.frames[k].impulse, row.action == 1, "step {}", k + 1);
        }
        assert_eq!(
            rec.frames.iter().filter(|f| f.impulse).count(),
            reference.impulses
        );
    }

    #[test]
    fn theta_before_stops_at_its_wall_contact() {
        let policy = ReplayPolicy::from_theta(THETA_BEFORE.to_vec()).unwrap();
        let rec = record(&CrankConfig::default(), 0, &policy, 16_000, 1).unwrap();
        let reference = rollout(
            &CrankConfig::default(),
            0,
            &mut PaperPolicy {
                theta: THETA_BEFORE,
            },
            16_000,
            false,
        )
        .unwrap();
        assert_eq!(rec.stop, Stop::Contact);
        assert_eq!(Some(rec.steps()), reference.first_contact_step);
        assert!(rec.frames.last().unwrap().contact);
        assert_eq!(rec.frames.iter().filter(|f| f.contact).count(), 1);
        assert!(rec.head_at(rec.steps() + 1).is_err());
    }

    #[test]
    fn the_replay_ends_before_the_pass_that_restarts_the_course() {
        let policy = ReplayPolicy::from_theta(THETA_AFTER.to_vec()).unwrap();
        let rec = record(&CrankConfig::default(), 0, &policy, 16_000, 1).unwrap();
        let pass = rec.first_pass_step.expect("theta_after passes from seed 0");
        assert_eq!(rec.stop, Stop::Passes);
        assert_eq!(rec.steps(), pass - 1);
        // The last head is just below the exit line y = 8.
        let head = rec.frames.last().unwrap().head();
        assert!(head.y < 8.0 && head.y > 7.9, "{head:?}");
    }

    #[test]
    fn bad_policies_and_settings_are_refused_with_a_reason() {
        let e = ReplayPolicy::from_theta(vec![1.0; 5]).unwrap_err();
        assert!(e.to_string().contains("got 5"), "{e}");
        let e = ReplayPolicy::from_theta(vec![1.0, f64::NAN, 0.0, 0.0]).unwrap_err();
        assert!(e.to_string().contains("theta_2"), "{e}");
        let e = ReplayPolicy::new(PolicyForm::Hierarchical, vec![0.0; 32]).unwrap_err();
        assert!(e.to_string().contains("62"), "{e}");
        let p = ReplayPolicy::from_theta(THETA_AFTER.to_vec()).unwrap();
        assert!(record(&CrankConfig::default(), 0, &p, 0, 1).is_err());
        assert!(record(&CrankConfig::default(), 0, &p, 10, 0).is_err());
        assert_eq!(
            ReplayPolicy::from_theta(vec![0.0; 62]).unwrap().form(),
            PolicyForm::Hierarchical
        );
        assert_eq!(
            ReplayPolicy::from_theta(vec![0.0; 32]).unwrap().form(),
            PolicyForm::Flat32
        );
    }
}
