//! The paper's experiments (section 4, Tables 1, 2 and 4): the catalogue of comparisons,
//! the settings of each method, and one seeded learning run.
//!
//! - [`Experiment`] and [`Method`] ([`catalogue`](self)): which methods make up each table, the
//!   paper's numbers, default runs and episodes, seed streams.
//! - [`MethodSettings::paper`]: everything one run of a method needs. Where the paper gives a
//!   number it is used; where it is silent (the step size alpha, the discount gamma, the
//!   regulariser delta, on-NAC's forgetting factor beta, the initial tree parameters) the
//!   choice is made here, once (`docs/reconstruction.md`; the learning constants and the
//!   diagnosis behind them in `docs/learning.md`). The same step rule, alpha, gamma and delta
//!   serve off-NAC and its baselines.
//! - [`run`]: one learning run, a pure function of its settings and its seed.
//! - [`scoring`]: what counts as a successful run (the paper's test, [`scoring::success`]),
//!   and the protocol's other pure parts: the per-run order and the verdict of the claims,
//!   the summaries of a method's runs, the tuning's grid, schedule, runaway guard and
//!   ranking.

#[cfg(feature = "serde")]
pub mod benchmark;
mod catalogue;
mod diagnostics;
#[cfg(feature = "serde")]
pub mod record;
mod runner;
pub mod scoring;
mod settings;
#[cfg(feature = "serde")]
pub mod table;
pub mod verdict;

pub use catalogue::{
    Claim, Entry, Experiment, FigureRun, HEADLINE_RUNS, MECHANISM_SEED_STREAM, Method, PAPER_RUNS,
    PaperResult, REUSE_SEED_STREAM, SEALED_MASTER_SEED, SWEEP_SEED_STREAM, Scale, TUNE_SEED_STREAM,
    run_seed,
};
pub use diagnostics::{layer_of_block, max_abs_leaf_coefficient};
pub use runner::{
    EpisodeDiagnostic, ExperimentError, RunOutcome, RunStart, run, run_diagnosed, run_start,
};
pub use settings::{
    DEFAULT_ALPHA, DEFAULT_BETA, DEFAULT_DELTA, DEFAULT_GAMMA, FAITHFUL_ALPHA, FAITHFUL_DAMPING,
    FAITHFUL_DELTA, InitialTheta, LearnerSettings, MethodSettings, PolicyForm, Profile,
    TunedConstants, initial_theta,
};
