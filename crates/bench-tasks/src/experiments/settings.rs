//! The settings of each method: the paper's where it gives them, this project's choices
//! where it is silent (`docs/reconstruction.md` lists them, `docs/learning.md` has the
//! diagnosis behind the learning constants), and theta_0.

use hier_policy::HierarchicalCpgPolicy;
use nac::{
    Exploration, LearningConstants, OffNacConfig, OnNacConfig, Policy, StartWeights, StepSize,
};
use rand::Rng;

use super::Method;
use crate::CrankConfig;

/// The policy parameterisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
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
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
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
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum LearnerSettings {
    /// Algorithm 2.
    OffNac(OffNacConfig),
    /// The on-policy baseline.
    OnNac(OnNacConfig),
}

/// Everything one run of a method needs.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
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

/// theta_0 for the policy form.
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
