//! Hyper-parameters, validated once: [`OffNacConfig`] -> [`ValidOffNacConfig`] and
//! [`OnNacConfig`] -> [`ValidOnNacConfig`]. The constants both learners share live in one
//! type, [`LearningConstants`]; the critic's own constants (gamma, lambda, delta, the
//! condition limit) are checked by lstdq, whose error is carried as [`ConfigError::Critic`].

use lstdq::{DEFAULT_MAX_CONDITION, LstdParams, Par, RestartConvention, SolveOptions};

use crate::behaviour::Exploration;
use crate::norm::norm_parts;
use crate::start_weights::StartWeights;
use crate::{ConfigError, NaturalGradient};

/// The largest number M of policy-improvement iterations per episode that
/// [`OffNacConfig::validate`] accepts: 65,536 solves of the critic on the same data are far
/// beyond any use (the paper's M is 1), and each adds an estimate to the episode's record.
pub const MAX_ITERATIONS: usize = 1 << 16;

/// How the natural gradient eta becomes a step (Algorithm 2, line 31). `docs/actor.md`
/// compares the three rules with the paper.
///
/// Every rule is applied in f64: a step smaller than f64's resolution at theta (|f eta_j|
/// below about 1e-16 |theta_j|, as with alpha = 1e-300) leaves theta_j as it was, while the
/// record gives the step that was asked for.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum StepSize {
    /// theta <- theta + alpha eta, as printed in Algorithm 2.
    Plain {
        /// alpha > 0.
        alpha: f64,
    },
    /// theta <- theta + alpha eta / |eta| (Euclidean norm): every step has length alpha, so
    /// the size of eta (which scales with the rewards and the number of stored samples)
    /// no longer matters. A zero eta gives no step.
    Normalised {
        /// alpha > 0, the length of each step.
        alpha: f64,
    },
    /// theta <- theta + alpha eta / sqrt(eta' (F + eps I) eta): a step of length alpha in the
    /// Fisher metric, the trust-region reading of the natural gradient (the expected KL
    /// divergence per step between the policies before and after is about alpha^2 / 2).
    /// Invariant to a linear reparameterisation of theta when eps = 0.
    ///
    /// F is the importance-weighted average Fisher information of the stored steps of the
    /// block being updated, F = sum_t rho_t phi~_t phi~_t' / sum_t rho_t, with phi~_t the
    /// compatible features and rho_t the per-step ratio recomputed at the current theta
    /// (Algorithm 2, lines 15-18); see [`NaturalGradient::fisher_quadratic`]. A zero
    /// eta' (F + eps I) eta gives no step.
    ///
    /// [`NaturalGradient::fisher_quadratic`]: crate::NaturalGradient::fisher_quadratic
    FisherNormalised {
        /// alpha > 0, the Fisher length of each step.
        alpha: f64,
        /// eps >= 0, the damping added to F: it bounds the Euclidean step by alpha / sqrt(eps)
        /// along directions the stored samples do not inform.
        damping: f64,
    },
    /// theta <- theta + alpha eta as printed, shortened to Fisher length `cap` where it is
    /// longer: the factor is min(alpha, cap / sqrt(eta' (F + eps I) eta)), with F as for
    /// [`StepSize::FisherNormalised`]. A large eta (an early, unsaturated policy) gives the
    /// Fisher-normalised step of length `cap`, a trust region; a small one (a saturated
    /// policy, whose eta vanishes) the plain step, which shrinks with it. A non-finite
    /// Fisher length gives no step.
    Capped {
        /// alpha > 0, the factor of the plain step.
        alpha: f64,
        /// cap > 0, the longest step in the Fisher metric.
        cap: f64,
        /// eps >= 0, the damping added to F.
        damping: f64,
    },
}

impl StepSize {
    /// alpha.
    pub fn alpha(&self) -> f64 {
        match *self {
            StepSize::Plain { alpha }
            | StepSize::Normalised { alpha }
            | StepSize::FisherNormalised { alpha, .. }
            | StepSize::Capped { alpha, .. } => alpha,
        }
    }

    /// eps of the Fisher rules (the Fisher-normalised and the capped step), `None` for the
    /// others.
    pub fn damping(&self) -> Option<f64> {
        match *self {
            StepSize::FisherNormalised { damping, .. } | StepSize::Capped { damping, .. } => {
                Some(damping)
            }
            StepSize::Plain { .. } | StepSize::Normalised { .. } => None,
        }
    }

    /// The same rule with another alpha.
    pub fn with_alpha(&self, alpha: f64) -> Self {
        match *self {
            StepSize::Plain { .. } => StepSize::Plain { alpha },
            StepSize::Normalised { .. } => StepSize::Normalised { alpha },
            StepSize::FisherNormalised { damping, .. } => {
                StepSize::FisherNormalised { alpha, damping }
            }
            StepSize::Capped { cap, damping, .. } => StepSize::Capped {
                alpha,
                cap,
                damping,
            },
        }
    }

    /// The factor f with theta <- theta + f eta for the estimate `gradient` (its eta and, for
    /// the Fisher rules, its eta' F eta).
    ///
    /// |eta| is computed so that it neither overflows nor underflows (the normalised step of
    /// an eta of 1e-200 or 1e200 has length alpha); only where alpha / |eta| itself exceeds
    /// f64 (|eta| below about 1e-308 alpha) is the factor infinite, and the learner refuses
    /// the step ([`NacError::NonFiniteUpdate`](crate::NacError::NonFiniteUpdate)).
    /// eta' F eta comes from the estimate as f64
    /// holds it: where it underflowed to zero (|eta| below about 1e-154), overflowed or is
    /// NaN, the Fisher rules make no step. The plain rule returns alpha whatever eta is, and
    /// the learner refuses a step that would make theta non-finite.
    pub fn factor(&self, gradient: &NaturalGradient) -> f64 {
        let squared_norm = || gradient.eta.iter().map(|x| x * x).sum::<f64>();
        // Without damping the length is sqrt(eta' F eta) alone: 0 x |eta|^2 would be NaN
        // where |eta|^2 overflows.
        let fisher_length = |damping: f64| {
            if damping == 0.0 {
                gradient.fisher_quadratic.sqrt()
            } else {
                (gradient.fisher_quadratic + damping * squared_norm()).sqrt()
            }
        };
        match *self {
            StepSize::Plain { alpha } => alpha,
            StepSize::Normalised { alpha } => {
                // alpha / (scale x unit), divided in two steps so that an |eta| beyond
                // f64::MAX still gives its (tiny) factor.
                let (scale, unit) = norm_parts(&gradient.eta);
                if unit > 0.0 {
                    alpha / scale / unit
                } else {
                    0.0
                }
            }
            StepSize::FisherNormalised { alpha, damping } => {
                let length = fisher_length(damping);
                if length > 0.0 && length.is_finite() {
                    alpha / length
                } else {
                    0.0
                }
            }
            StepSize::Capped {
                alpha,
                cap,
                damping,
            } => {
                let length = fisher_length(damping);
                if !length.is_finite() {
                    0.0
                } else if alpha * length > cap {
                    cap / length
                } else {
                    alpha
                }
            }
        }
    }

    fn validate(&self) -> Result<(), ConfigError> {
        let alpha = self.alpha();
        if !(alpha.is_finite() && alpha > 0.0) {
            return Err(ConfigError::InvalidStepSize { alpha });
        }
        if let Some(damping) = self.damping()
            && !(damping.is_finite() && damping >= 0.0)
        {
            return Err(ConfigError::InvalidFisherDamping { damping });
        }
        if let StepSize::Capped { cap, .. } = *self
            && !(cap.is_finite() && cap > 0.0)
        {
            return Err(ConfigError::InvalidStepCap { cap });
        }
        Ok(())
    }
}

/// How the regulariser delta enters the critic's solve (Algorithm 2, line 29).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum DeltaScale {
    /// (A + delta I) w = b, as printed: delta is absolute, while A is a sum over the samples,
    /// so the same delta damps a critic of few samples (on-NAC's one episode) harder than
    /// one of many (off-NAC's store of K).
    #[default]
    Absolute,
    /// (A + N delta I) w = b with N the number of samples in A: the stored steps for
    /// off-NAC, and for on-NAC the forgetful count N <- beta N + T. This is the absolute
    /// rule applied to the average A / N, so delta means the same for every store size.
    PerSample,
}

/// Which importance weights off-NAC's critic uses (Algorithm 2, line 16).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum ImportanceWeights {
    /// rho_t = pi_theta(a_t | s_t) / b(a_t | s_t), recomputed at the current theta (the paper).
    #[default]
    Recomputed,
    /// rho_t = 1 for every stored step: a diagnostic for ablations, which treats the stored
    /// trajectories as if the current policy had generated them (biased whenever theta has
    /// moved away from the behaviour parameters).
    Unit,
}

/// The constants off-NAC and on-NAC share: the step rule of Algorithm 2, line 31, the
/// critic's discount, eligibility, regulariser and condition limit (lines 20-29), and the
/// episode length T.
///
/// The defaults are placeholders where the paper is silent ("best tuned by hand"): alpha,
/// gamma and delta must be chosen per task. lambda = 0.999 and T = 3000 are section 4.2's.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LearningConstants {
    /// The step rule and alpha (line 31).
    pub step_size: StepSize,
    /// Discount gamma in [0, 1].
    pub gamma: f64,
    /// Eligibility lambda in [0, 1].
    pub lambda: f64,
    /// Regulariser delta >= 0 of line 29.
    pub delta: f64,
    /// Whether delta is absolute or per sample of A.
    pub delta_scale: DeltaScale,
    /// The largest condition number of A + delta I the critic accepts (lstdq's default 1e12).
    pub max_condition: f64,
    /// T: the maximum number of steps of an episode (section 4.1: 3000). `usize::MAX` means
    /// "until the task ends the episode" (a terminal or truncated step); the trajectory's
    /// memory grows with the steps actually taken, not with T.
    pub max_steps: usize,
}

impl Default for LearningConstants {
    fn default() -> Self {
        Self {
            step_size: StepSize::Plain { alpha: 0.1 },
            gamma: 0.99,
            lambda: 0.999,
            delta: 1e-6,
            delta_scale: DeltaScale::Absolute,
            max_condition: DEFAULT_MAX_CONDITION,
            max_steps: 3000,
        }
    }
}

impl LearningConstants {
    /// Checks alpha > 0 and T >= 1 here, and the critic's constants through lstdq
    /// ([`LstdParams::new`], [`SolveOptions::new`]); returns them in lstdq's form.
    pub(crate) fn validate(
        &self,
        restart: RestartConvention,
    ) -> Result<(LstdParams, SolveOptions), ConfigError> {
        self.step_size.validate()?;
        if self.max_steps == 0 {
            return Err(ConfigError::ZeroMaxSteps);
        }
        let params = LstdParams::new(self.gamma, self.lambda, self.delta)?.with_restart(restart);
        let solve = SolveOptions::new(self.delta)?.with_max_condition(self.max_condition)?;
        Ok((params, solve))
    }
}

/// The hyper-parameters of off-NAC (Algorithm 2). Build one (start from
/// [`OffNacConfig::default`]), then [`OffNacConfig::validate`] it.
///
/// The defaults are the paper's section 4.2 settings where it gives them (K = 10, K0 = 0,
/// M = 1, sigma = 0, g_0 = 1, and the [`LearningConstants`] defaults).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct OffNacConfig {
    /// The step rule, the critic's constants and T, shared with on-NAC.
    pub constants: LearningConstants,
    /// K: the number of most recent trajectories kept (Algorithm 2, line 2). K >= 1.
    pub capacity: usize,
    /// K0: learning starts in episode l = K0, when K0 + 1 trajectories are stored
    /// (Algorithm 2, line 11). K0 <= K.
    pub initial_trajectories: usize,
    /// M: policy-improvement iterations per episode on the same data (line 13).
    /// 1 <= M <= [`MAX_ITERATIONS`].
    pub iterations: usize,
    /// How sigma of eq. 21 evolves over episodes (lines 3 and 33).
    pub exploration: Exploration,
    /// How the start weights g are set (line 9).
    pub start_weights: StartWeights,
    /// How a start weight g_t > 0 at t >= 1 enters the critic's trace (see lstdq).
    pub restart: RestartConvention,
    /// The importance weights of the critic: recomputed (the paper) or forced to one (an
    /// ablation).
    pub importance_weights: ImportanceWeights,
    /// Threads for the critic's block products (lines 26-27). `Par::Seq` (the default) is
    /// right when independent runs already occupy the cores; `Par::rayon(n)` speeds up a single
    /// learner. It does not change the mathematics (only the summation order of the products),
    /// so it is not part of the serialised settings.
    #[cfg_attr(feature = "serde", serde(skip, default = "sequential"))]
    pub critic_parallelism: Par,
}

/// The critic's parallelism of settings read from a file: sequential.
#[cfg(feature = "serde")]
fn sequential() -> Par {
    Par::Seq
}

impl Default for OffNacConfig {
    fn default() -> Self {
        Self {
            constants: LearningConstants::default(),
            capacity: 10,
            initial_trajectories: 0,
            iterations: 1,
            exploration: Exploration::Constant { sigma: 0.0 },
            start_weights: StartWeights::InitialState,
            restart: RestartConvention::StateRestart,
            importance_weights: ImportanceWeights::Recomputed,
            critic_parallelism: Par::Seq,
        }
    }
}

impl OffNacConfig {
    /// Checks every constraint: K >= 1, K0 <= K, 1 <= M <= [`MAX_ITERATIONS`], sigma >= 0,
    /// and the shared [`LearningConstants`] (alpha > 0, T >= 1, and the critic's constants
    /// through lstdq).
    pub fn validate(&self) -> Result<ValidOffNacConfig, ConfigError> {
        if self.capacity == 0 {
            return Err(ConfigError::ZeroCapacity);
        }
        if self.initial_trajectories > self.capacity {
            return Err(ConfigError::InitialExceedsCapacity {
                initial: self.initial_trajectories,
                capacity: self.capacity,
            });
        }
        if self.iterations == 0 {
            return Err(ConfigError::ZeroIterations);
        }
        if self.iterations > MAX_ITERATIONS {
            return Err(ConfigError::TooManyIterations {
                iterations: self.iterations,
                max: MAX_ITERATIONS,
            });
        }
        self.exploration.validate()?;
        let (params, solve) = self.constants.validate(self.restart)?;
        Ok(ValidOffNacConfig {
            config: self.clone(),
            params,
            solve,
        })
    }
}

/// An [`OffNacConfig`] that passed validation; the learner accepts only this.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidOffNacConfig {
    config: OffNacConfig,
    params: LstdParams,
    solve: SolveOptions,
}

impl ValidOffNacConfig {
    /// The validated settings.
    pub fn get(&self) -> &OffNacConfig {
        &self.config
    }

    /// gamma, lambda, delta and the restart convention for lstdq.
    pub fn lstd_params(&self) -> LstdParams {
        self.params
    }

    /// delta and the condition limit for lstdq's solve.
    pub fn solve_options(&self) -> SolveOptions {
        self.solve
    }
}

/// The hyper-parameters of the on-policy NAC baseline (Peters and Schaal 2008; see
/// `docs/actor.md`): LSTD-Q(lambda) on current-policy samples, statistics scaled by the
/// forgetting factor beta after each update, one update per episode.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct OnNacConfig {
    /// The step rule, the critic's constants and T, shared with off-NAC.
    pub constants: LearningConstants,
    /// Forgetting factor beta in [0, 1]: before adding an episode's statistics the old ones
    /// are multiplied by beta (beta = 0: forget everything, the unbiased case).
    pub forgetting: f64,
}

impl Default for OnNacConfig {
    fn default() -> Self {
        Self {
            constants: LearningConstants::default(),
            forgetting: 0.0,
        }
    }
}

impl OnNacConfig {
    /// Checks beta in [0, 1] and the shared [`LearningConstants`].
    pub fn validate(&self) -> Result<ValidOnNacConfig, ConfigError> {
        let (params, solve) = self.constants.validate(RestartConvention::StateRestart)?;
        if !(0.0..=1.0).contains(&self.forgetting) {
            return Err(ConfigError::InvalidForgetting {
                beta: self.forgetting,
            });
        }
        Ok(ValidOnNacConfig {
            config: self.clone(),
            params,
            solve,
        })
    }
}

/// An [`OnNacConfig`] that passed validation.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidOnNacConfig {
    config: OnNacConfig,
    params: LstdParams,
    solve: SolveOptions,
}

impl ValidOnNacConfig {
    /// The validated settings.
    pub fn get(&self) -> &OnNacConfig {
        &self.config
    }

    /// gamma, lambda and delta for lstdq.
    pub fn lstd_params(&self) -> LstdParams {
        self.params
    }

    /// delta and the condition limit for lstdq's solve.
    pub fn solve_options(&self) -> SolveOptions {
        self.solve
    }
}
