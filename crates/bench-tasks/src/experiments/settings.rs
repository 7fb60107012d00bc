//! The settings of each method: the paper's where it gives them, this project's choices
//! where it is silent (`docs/reconstruction.md` lists them, `docs/learning.md` has the
//! diagnosis behind the learning constants), and theta_0.

use hier_policy::HierarchicalCpgPolicy;
use nac::{
    DeltaScale, Exploration, LearningConstants, OffNacConfig, OnNacConfig, Policy, StartWeights,
    StepSize,
};
use rand::Rng;

use super::{Experiment, Method};
use crate::{CrankConfig, StartDistribution};

/// A named protocol: the step rule, the critic's regulariser, Table 4's start and test.
/// Every profile keeps the paper's K, K0, M, lambda, sigma schedules, T and the tasks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Profile {
    /// The constant set of the first reproduction, whose results `docs/results.md` reports:
    /// Euclidean-normalised steps of length [`DEFAULT_ALPHA`], absolute delta =
    /// [`DEFAULT_DELTA`], gamma = [`DEFAULT_GAMMA`], on-NAC beta = [`DEFAULT_BETA`]; Table 4's
    /// flat policy started from the tree's start copied to its leaves and both Table 4
    /// methods tested from either section of the course.
    FirstReproduction,
    /// The protocol closer to the paper: the Fisher-normalised step (a trust region in the
    /// policy's own metric, invariant to the tree's layer scales) with damping
    /// [`FAITHFUL_DAMPING`], delta per sample of A ([`FAITHFUL_DELTA`], inside the range of
    /// the store's Fisher eigenvalues), Table 4's flat theta_0 drawn independently per leaf
    /// from the paper's range U[-10, 10], and both Table 4 methods tested from the first
    /// straight. alpha = [`FAITHFUL_ALPHA`] is the centre of `cargo xtask tune`'s grid, not
    /// a tuned value.
    Faithful,
    /// The default of `cargo xtask reproduce`: [`Profile::Faithful`] with each method's own
    /// step rule, alpha, eps and delta as the pre-registered protocol's tuning
    /// (`docs/protocol.md`, `cargo xtask tune --protocol`) chose them on training seeds
    /// ([`TunedConstants::of`]), every method of a comparison tuned with the same grid and
    /// budget, the step rule an axis of the grid.
    Tuned,
    /// The constants the tuned profile had before the protocol: the tunings repeated under
    /// one solver iteration (records `*-solver1`, revision 91e81b8), whose step rule was
    /// chosen per experiment by the paper's method. Kept to recompute the validation-set
    /// results of `docs/results-archive.md`.
    TunedSolver1,
    /// The constants of the first tunings, under four solver iterations per physics step
    /// (records without the suffix), with the simulator's four iterations. Kept to recompute
    /// the four-iteration results of `docs/results-archive.md`.
    TunedFourIterations,
}

impl Profile {
    /// Every profile.
    pub const ALL: [Profile; 5] = [
        Profile::FirstReproduction,
        Profile::Faithful,
        Profile::Tuned,
        Profile::TunedSolver1,
        Profile::TunedFourIterations,
    ];

    /// The short name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Profile::FirstReproduction => "first-reproduction",
            Profile::Faithful => "faithful",
            Profile::Tuned => "tuned",
            Profile::TunedSolver1 => "tuned-solver1",
            Profile::TunedFourIterations => "tuned-four-iterations",
        }
    }

    /// The profile of a short name.
    pub fn from_name(name: &str) -> Option<Profile> {
        Profile::ALL.into_iter().find(|p| p.name() == name)
    }
}

/// alpha of the [`Profile::Faithful`] step: the Fisher length of each step, so that the
/// expected KL divergence per stored step between the policies before and after is about
/// alpha^2 / 2.
pub const FAITHFUL_ALPHA: f64 = 0.3;
/// eps of the [`Profile::Faithful`] step: bounds the Euclidean step by alpha / sqrt(eps)
/// along directions the store does not inform.
pub const FAITHFUL_DAMPING: f64 = 1e-4;
/// delta per sample of A in [`Profile::Faithful`]: A / N is of the order of the policy's
/// Fisher matrix, whose eigenvalues on the crank task lie between about 1e-2 and 1, so
/// 1e-2 damps only the least-informed directions.
pub const FAITHFUL_DELTA: f64 = 1e-2;

/// One method's constants under a tuned profile: the choice of a `cargo xtask tune` run
/// (successive halving on training seeds, the same grid and budget for every method of the
/// experiment), whose record `docs/figures/results/tuning/RECORD/tune.json` is committed.
///
/// - [`Profile::Tuned`]: the pre-registered protocol's tunings (`docs/protocol.md`; records
///   `protocol-table1`, `protocol-table2`, `protocol-table4`), four training runs per
///   candidate in the first round, the step rule an axis of each method's grid.
/// - [`Profile::TunedSolver1`]: the tunings repeated under the simulator's one solver
///   iteration per physics step (records `*-solver1`, revision 91e81b8), whose step rule was
///   chosen per experiment by the training scores of the paper's own method (the
///   Fisher-normalised step for Tables 1 and 2, the plain step of line 31 for Table 4).
/// - [`Profile::TunedFourIterations`]: the first tunings, under four solver iterations
///   (records without the suffix).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TunedConstants {
    /// The step rule with its alpha (and eps).
    pub step_size: StepSize,
    /// delta per sample of A.
    pub delta: f64,
    /// The tuning record the constants come from (a directory name).
    pub record: &'static str,
}

impl TunedConstants {
    /// The tuned constants of `method` under [`Profile::Tuned`], the protocol's.
    pub fn of(method: Method) -> TunedConstants {
        Self::of_profile(method, Profile::Tuned).unwrap_or_else(|| unreachable!())
    }

    /// The tuned constants of `method` under one of the tuned profiles ([`Profile::Tuned`],
    /// [`Profile::TunedSolver1`], [`Profile::TunedFourIterations`]); `None` for the others.
    pub fn of_profile(method: Method, profile: Profile) -> Option<TunedConstants> {
        let fisher = |alpha, damping, delta, record| TunedConstants {
            step_size: StepSize::FisherNormalised { alpha, damping },
            delta,
            record,
        };
        let plain = |alpha, delta, record| TunedConstants {
            step_size: StepSize::Plain { alpha },
            delta,
            record,
        };
        Some(match profile {
            Profile::Tuned => match method {
                Method::OffNac => fisher(3.0, 1e-4, 0.1, "protocol-table1"),
                Method::OnNac => fisher(3.0, 1e-4, 0.01, "protocol-table1"),
                Method::OnNacUnbiased => fisher(3.0, 1e-4, 0.1, "protocol-table1"),
                Method::OffNac0 => fisher(3.0, 1e-4, 0.01, "protocol-table2"),
                Method::OffNac2 => fisher(1.0, 1e-4, 0.1, "protocol-table2"),
                Method::Hierarchical => plain(10_000.0, 0.01, "protocol-table4"),
                Method::Flat32 => plain(100_000.0, 0.01, "protocol-table4"),
            },
            Profile::TunedSolver1 => match method {
                Method::OffNac => fisher(0.3, 1e-4, 0.1, "table1-fisher-solver1"),
                Method::OnNac => fisher(1.0, 1e-4, 0.1, "table1-fisher-solver1"),
                Method::OnNacUnbiased => fisher(1.0, 1e-4, 0.01, "table1-fisher-solver1"),
                Method::OffNac0 | Method::OffNac2 => {
                    fisher(1.0, 1e-4, 0.1, "table2-fisher-solver1")
                }
                // The grid widened to alpha = 1e5 (under four iterations the tree's choice was
                // the same as on the first grid, 10 to 1e4, whose top it was, and the flat
                // policy's moved from 1000 to 1e5; under one iteration the flat policy chose
                // 3e4).
                Method::Hierarchical => plain(10_000.0, 0.01, "table4-plain-wide-solver1"),
                Method::Flat32 => plain(30_000.0, 0.01, "table4-plain-wide-solver1"),
            },
            Profile::TunedFourIterations => match method {
                Method::OffNac => fisher(1.0, 1e-4, 0.1, "table1-fisher"),
                Method::OnNac => fisher(0.3, 1e-4, 0.1, "table1-fisher"),
                Method::OnNacUnbiased => fisher(1.0, 1e-4, 0.01, "table1-fisher"),
                Method::OffNac0 | Method::OffNac2 => fisher(1.0, 1e-4, 0.1, "table2-fisher"),
                Method::Hierarchical => plain(10_000.0, 0.01, "table4-plain-wide"),
                Method::Flat32 => plain(100_000.0, 0.01, "table4-plain-wide"),
            },
            Profile::FirstReproduction | Profile::Faithful => return None,
        })
    }
}

/// The simulator's solver iterations per physics step of [`Profile::TunedFourIterations`].
pub const FOUR_SOLVER_ITERATIONS: usize = 4;

/// The policy parameterisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum PolicyForm {
    /// Eq. 28-30: four parameters on the eight Gaussians of section 4.1.
    Flat4,
    /// Eq. 33: 32 parameters on the leaves of Table 3.
    Flat32,
    /// Eq. 31-32: the binary tree of height 5 over the same leaves (62 parameters).
    Hierarchical,
}

/// How theta_0 is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum InitialTheta {
    /// Every coordinate ~ U[low, high] (Tables 1 and 2).
    Uniform {
        /// Lower end.
        low: f64,
        /// Upper end.
        high: f64,
    },
    /// Table 4 (the paper is silent): the two layer-1 parameters ~ U[low, high] (wall on the
    /// left, wall on the right), every lower tree parameter 1. The flat 32-parameter policy
    /// starts from the same policy: Theta_i = the layer-1 parameter above leaf i.
    TreeTop {
        /// Lower end.
        low: f64,
        /// Upper end.
        high: f64,
    },
}

/// Which learner runs and with which settings.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum LearnerSettings {
    /// Algorithm 2.
    OffNac(OffNacConfig),
    /// The on-policy baseline.
    OnNac(OnNacConfig),
}

/// Everything one run of a method needs.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MethodSettings {
    /// The method.
    pub method: Method,
    /// The policy.
    pub policy: PolicyForm,
    /// theta_0.
    pub initial: InitialTheta,
    /// The task (course, start states, episode rules).
    pub task: CrankConfig,
    /// The learner.
    pub learner: LearnerSettings,
    /// The release schedule of the hierarchical method (mu_n, sigma_H), eq. 25.
    pub release: Option<(Vec<f64>, f64)>,
    /// The test after learning: passes wanted without a wall contact.
    pub passes_for_success: usize,
    /// The test's step limit.
    pub evaluation_steps: usize,
    /// Where the test starts the robot, when not the task's own start distribution.
    pub evaluation_start: Option<StartDistribution>,
}

/// The step size both Table 1 methods use: normalised steps of length alpha
/// (`docs/learning.md` has the sweep that chose it).
pub const DEFAULT_ALPHA: f64 = 8.0;
/// The discount gamma of every method. A crash is credited to turns made hundreds to a
/// thousand steps before it, so the horizon 1 / (1 - gamma) must exceed that; 0.99 (100 steps)
/// could not learn (`docs/learning.md`).
pub const DEFAULT_GAMMA: f64 = 0.9999;
/// The regulariser delta of every method (Algorithm 2, line 29).
///
/// It is large on purpose. The compatible features of eq. 30 are nearly collinear in pairs
/// (psi_1 - psi_5 with psi_3 - psi_7, psi_2 - psi_6 with psi_4 - psi_8), so the policy's
/// Fisher information over a store of ten 3000-step episodes has eigenvalues from about 3 down
/// to 1e-5 (condition 1e3-1e4). With delta = 1e-6 the noise of eta along the two weakest
/// directions is amplified by that condition number and the normalised step spends its whole
/// length there: theta random-walks along them with a random sign. delta = 1000 dominates the
/// advantage block of A (its entries are of order 0.1-10), which damps those directions; eta
/// then points along a baseline-corrected gradient, whose direction agrees with
/// finite differences of the return (`docs/learning.md`).
pub const DEFAULT_DELTA: f64 = 1000.0;
/// On-NAC's forgetting factor beta, tuned with the same budget as off-NAC's constants
/// (`docs/learning.md`: at the shared alpha, gamma and delta, beta = 0.9 passed 16 of 16 seeds,
/// against 9 of 16 at beta = 0).
pub const DEFAULT_BETA: f64 = 0.9;

impl MethodSettings {
    /// The paper's settings of `method`, with this project's choices where it is silent.
    pub fn paper(method: Method) -> Self {
        // One set of learning constants for off-NAC and its baselines.
        let constants = LearningConstants {
            step_size: StepSize::Normalised {
                alpha: DEFAULT_ALPHA,
            },
            gamma: DEFAULT_GAMMA,
            lambda: 0.999,
            delta: DEFAULT_DELTA,
            max_steps: 3000,
            ..LearningConstants::default()
        };
        let off = OffNacConfig {
            constants: constants.clone(),
            capacity: 10,
            initial_trajectories: 0,
            iterations: 1,
            exploration: Exploration::Constant { sigma: 0.0 },
            start_weights: StartWeights::InitialState,
            ..OffNacConfig::default()
        };
        let table1_theta = InitialTheta::Uniform {
            low: -10.0,
            high: 0.0,
        };
        let table2_theta = InitialTheta::Uniform {
            low: 39.0,
            high: 41.0,
        };
        let hier = OffNacConfig {
            capacity: 50,
            initial_trajectories: 9,
            iterations: 5,
            start_weights: StartWeights::paper_collision_window(),
            ..off.clone()
        };
        let base = |policy, initial, task, learner| MethodSettings {
            method,
            policy,
            initial,
            task,
            learner,
            release: None,
            passes_for_success: 2,
            evaluation_steps: 40_000,
            evaluation_start: None,
        };
        match method {
            Method::OffNac => base(
                PolicyForm::Flat4,
                table1_theta,
                CrankConfig::default(),
                LearnerSettings::OffNac(off),
            ),
            Method::OnNac | Method::OnNacUnbiased => base(
                PolicyForm::Flat4,
                table1_theta,
                CrankConfig::default(),
                LearnerSettings::OnNac(OnNacConfig {
                    constants,
                    forgetting: if method == Method::OnNac {
                        DEFAULT_BETA
                    } else {
                        0.0
                    },
                }),
            ),
            Method::OffNac0 => base(
                PolicyForm::Flat4,
                table2_theta,
                CrankConfig::default(),
                LearnerSettings::OffNac(off),
            ),
            Method::OffNac2 => base(
                PolicyForm::Flat4,
                table2_theta,
                CrankConfig::default(),
                LearnerSettings::OffNac(OffNacConfig {
                    exploration: Exploration::hyperbolic(2.0),
                    ..off
                }),
            ),
            Method::Hierarchical => MethodSettings {
                release: Some((vec![10.0, 30.0, 50.0, 70.0, 90.0], 20.0)),
                ..base(
                    PolicyForm::Hierarchical,
                    InitialTheta::TreeTop {
                        low: -10.0,
                        high: 10.0,
                    },
                    CrankConfig::experiment_4_3(),
                    LearnerSettings::OffNac(hier),
                )
            },
            Method::Flat32 => base(
                PolicyForm::Flat32,
                InitialTheta::TreeTop {
                    low: -10.0,
                    high: 10.0,
                },
                CrankConfig::experiment_4_3(),
                LearnerSettings::OffNac(hier),
            ),
        }
    }

    /// The settings of `method` under `profile` ([`MethodSettings::paper`] is
    /// [`Profile::FirstReproduction`]).
    pub fn with_profile(method: Method, profile: Profile) -> Self {
        if let Some(tuned) = TunedConstants::of_profile(method, profile) {
            let mut settings = Self::with_profile(method, Profile::Faithful);
            let constants = settings.constants_mut();
            constants.step_size = tuned.step_size;
            constants.delta = tuned.delta;
            if profile == Profile::TunedFourIterations {
                settings.task.snake.solver_iterations = FOUR_SOLVER_ITERATIONS;
            }
            return settings;
        }
        let mut settings = Self::paper(method);
        match profile {
            Profile::FirstReproduction
            | Profile::Tuned
            | Profile::TunedSolver1
            | Profile::TunedFourIterations => {}
            Profile::Faithful => {
                let constants = settings.constants_mut();
                constants.step_size = StepSize::FisherNormalised {
                    alpha: FAITHFUL_ALPHA,
                    damping: FAITHFUL_DAMPING,
                };
                constants.delta = FAITHFUL_DELTA;
                constants.delta_scale = DeltaScale::PerSample;
                if method.experiment() == Experiment::Table4 {
                    // The test from the first straight only, so that the whole course is
                    // tested in every run (the learning episodes keep section 4.3's two
                    // start sections).
                    settings.evaluation_start = Some(StartDistribution::FirstSectionOfTwo);
                }
                if method == Method::Flat32 {
                    // 32 independent draws from the paper's range, not the tree's
                    // 2-dimensional start copied to 16 leaves each.
                    settings.initial = InitialTheta::Uniform {
                        low: -10.0,
                        high: 10.0,
                    };
                }
            }
        }
        settings
    }

    /// Checks every setting with the library that owns it, before any run: the learner's
    /// configuration (`nac`'s `validate`, which checks the critic's constants through
    /// `lstdq`), the learning task and the test's task (`CrankConfig::validate`, the
    /// simulator's parameters through `cpg-snake`), the release schedule (`hier-policy`),
    /// and the test's own numbers (at least one pass wanted, at least one step). A run of
    /// settings that pass this check starts; it may still stop on the simulator or a critic
    /// failure.
    pub fn validate(&self) -> Result<(), super::ExperimentError> {
        self.initial.check()?;
        match &self.learner {
            LearnerSettings::OffNac(c) => {
                c.validate()?;
            }
            LearnerSettings::OnNac(c) => {
                c.validate()?;
            }
        }
        self.task.validate()?;
        self.evaluation_task().validate()?;
        self.task.snake.validate().map_err(crate::TaskError::from)?;
        if let (Some((mu, sigma_h)), LearnerSettings::OffNac(c)) = (&self.release, &self.learner) {
            let tree = HierarchicalCpgPolicy::new().tree();
            hier_policy::LayerRelease::new(tree, c.initial_trajectories, mu.clone(), *sigma_h)?;
        }
        if self.passes_for_success == 0 || self.evaluation_steps == 0 {
            return Err(super::ExperimentError::Test {
                passes: self.passes_for_success,
                steps: self.evaluation_steps,
            });
        }
        Ok(())
    }

    /// The task of the test after learning: the learning task with the test's start.
    pub fn evaluation_task(&self) -> CrankConfig {
        let mut task = self.task.clone();
        if let Some(start) = self.evaluation_start {
            task.start = start;
        }
        task
    }

    /// The learner's step rule, critic constants and episode length.
    pub fn constants(&self) -> &LearningConstants {
        match &self.learner {
            LearnerSettings::OffNac(c) => &c.constants,
            LearnerSettings::OnNac(c) => &c.constants,
        }
    }

    /// The same, to change.
    pub fn constants_mut(&mut self) -> &mut LearningConstants {
        match &mut self.learner {
            LearnerSettings::OffNac(c) => &mut c.constants,
            LearnerSettings::OnNac(c) => &mut c.constants,
        }
    }

    /// Sets alpha (keeping the step rule).
    pub fn with_alpha(mut self, alpha: f64) -> Self {
        let step = &mut self.constants_mut().step_size;
        *step = step.with_alpha(alpha);
        self
    }

    /// Sets gamma.
    pub fn with_gamma(mut self, gamma: f64) -> Self {
        self.constants_mut().gamma = gamma;
        self
    }

    /// Sets the regulariser delta.
    pub fn with_delta(mut self, delta: f64) -> Self {
        self.constants_mut().delta = delta;
        self
    }
}

impl InitialTheta {
    /// Whether the range can be drawn from: both ends finite, `low <= high`, and the width
    /// `high - low` finite (the uniform draw computes it).
    pub fn check(&self) -> Result<(), super::ExperimentError> {
        let (InitialTheta::Uniform { low, high } | InitialTheta::TreeTop { low, high }) = *self;
        let reason = if !(low.is_finite() && high.is_finite()) {
            Some("has an end that is not finite")
        } else if low > high {
            Some("is empty: its lower end exceeds its upper end")
        } else if !(high - low).is_finite() {
            Some("is wider than the largest f64")
        } else {
            None
        };
        match reason {
            Some(reason) => Err(super::ExperimentError::InitialTheta { low, high, reason }),
            None => Ok(()),
        }
    }
}

/// theta_0 for the policy form.
///
/// # Panics
///
/// If the range fails [`InitialTheta::check`] (the random-number generator cannot draw from
/// it); [`run_start`](super::run_start) checks it first.
pub fn initial_theta<R: Rng + ?Sized>(
    form: PolicyForm,
    initial: InitialTheta,
    rng: &mut R,
) -> Vec<f64> {
    let dim = match form {
        PolicyForm::Flat4 => 4,
        PolicyForm::Flat32 => 32,
        PolicyForm::Hierarchical => HierarchicalCpgPolicy::new().parameter_dim(),
    };
    match initial {
        InitialTheta::Uniform { low, high } => {
            (0..dim).map(|_| rng.random_range(low..=high)).collect()
        }
        InitialTheta::TreeTop { low, high } => {
            let top = [rng.random_range(low..=high), rng.random_range(low..=high)];
            match form {
                PolicyForm::Hierarchical => HierarchicalCpgPolicy::new().initial_theta(top),
                // Leaves 1-16 sit under the layer-1 node 1, leaves 17-32 under node 2.
                PolicyForm::Flat32 => (0..32)
                    .map(|i| if i < 16 { top[0] } else { top[1] })
                    .collect(),
                PolicyForm::Flat4 => vec![top[0], top[0], top[1], top[1]],
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_first_reproduction_profile_is_the_paper_settings_of_before() {
        for method in Method::ALL {
            let settings = MethodSettings::with_profile(method, Profile::FirstReproduction);
            assert_eq!(settings, MethodSettings::paper(method));
            assert_eq!(
                settings.constants().step_size,
                StepSize::Normalised {
                    alpha: DEFAULT_ALPHA
                }
            );
            assert_eq!(settings.constants().delta_scale, DeltaScale::Absolute);
            assert_eq!(settings.evaluation_task(), settings.task);
        }
        for profile in Profile::ALL {
            assert_eq!(Profile::from_name(profile.name()), Some(profile));
        }
    }

    #[test]
    fn the_tuned_profiles_are_the_faithful_one_with_each_methods_own_constants() {
        let tuned_profiles = [
            Profile::Tuned,
            Profile::TunedSolver1,
            Profile::TunedFourIterations,
        ];
        for profile in tuned_profiles {
            for method in Method::ALL {
                let tuned = MethodSettings::with_profile(method, profile);
                let faithful = MethodSettings::with_profile(method, Profile::Faithful);
                let choice = TunedConstants::of_profile(method, profile).unwrap();
                assert_eq!(tuned.constants().step_size, choice.step_size);
                assert_eq!(tuned.constants().delta, choice.delta);
                assert_eq!(tuned.constants().delta_scale, DeltaScale::PerSample);
                // Everything else is the faithful profile's, but for the four-iteration
                // profile's physics.
                let mut back = tuned.clone();
                *back.constants_mut() = faithful.constants().clone();
                let iterations = if profile == Profile::TunedFourIterations {
                    FOUR_SOLVER_ITERATIONS
                } else {
                    faithful.task.snake.solver_iterations
                };
                assert_eq!(back.task.snake.solver_iterations, iterations);
                back.task.snake = faithful.task.snake.clone();
                assert_eq!(back, faithful);
                assert!(choice.record.contains(method.experiment().name()));
            }
        }
        assert_eq!(
            TunedConstants::of_profile(Method::OffNac, Profile::Faithful),
            None
        );
        // Before the protocol, one step rule per experiment, shared by the methods it
        // compares; the protocol makes the rule each method's own axis.
        for profile in [Profile::TunedSolver1, Profile::TunedFourIterations] {
            for experiment in [Experiment::Table1, Experiment::Table2, Experiment::Table4] {
                let rules: Vec<_> = Method::ALL
                    .into_iter()
                    .filter(|m| m.experiment() == experiment)
                    .map(|m| {
                        std::mem::discriminant(
                            &TunedConstants::of_profile(m, profile).unwrap().step_size,
                        )
                    })
                    .collect();
                assert!(rules.len() >= 2);
                assert!(rules.iter().all(|r| *r == rules[0]), "{experiment:?}");
            }
        }
    }

    #[test]
    fn the_faithful_profile_draws_every_leaf_and_tests_from_the_first_straight() {
        let flat = MethodSettings::with_profile(Method::Flat32, Profile::Faithful);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let theta0 = initial_theta(flat.policy, flat.initial, &mut rng);
        assert_eq!(theta0.len(), 32);
        assert!(theta0.iter().all(|t| (-10.0..=10.0).contains(t)));
        // Independent draws: not two blocks of 16 equal values, as the tree's start gives.
        let mut distinct = theta0.clone();
        distinct.sort_by(f64::total_cmp);
        distinct.dedup();
        assert_eq!(distinct.len(), 32);
        // The tree keeps its documented start.
        let tree = MethodSettings::with_profile(Method::Hierarchical, Profile::Faithful);
        assert_eq!(
            tree.initial,
            MethodSettings::paper(Method::Hierarchical).initial
        );
        for method in Method::ALL {
            let settings = MethodSettings::with_profile(method, Profile::Faithful);
            assert!(matches!(
                settings.constants().step_size,
                StepSize::FisherNormalised { .. }
            ));
            assert_eq!(settings.constants().delta_scale, DeltaScale::PerSample);
            let test_start = settings.evaluation_task().start;
            if method.experiment() == Experiment::Table4 {
                assert_eq!(settings.task.start, StartDistribution::TwoSections);
                assert_eq!(test_start, StartDistribution::FirstSectionOfTwo);
            } else {
                assert_eq!(test_start, settings.task.start);
            }
        }
    }
}
