//! Which coordinates of theta one policy-improvement iteration trains.

use std::ops::Range;

use rand::RngCore;

/// Chooses the block of theta that a policy-improvement iteration trains; the other
/// coordinates stay frozen. The critic's advantage features are then the compatible features
/// of that block only, so eta is the natural gradient in the block's coordinates.
///
/// The hierarchical off-NAC of section 3.2 draws a tree layer per iteration (eq. 25); see
/// `hier_policy::LayerRelease`. The default, [`AllParameters`], trains everything.
pub trait BlockSchedule {
    /// The block for iteration `iteration` (from 0) of episode `episode` (l in eq. 25) of a
    /// policy with `parameter_dim` parameters. Must be non-empty and within bounds; the learner
    /// checks.
    fn block(
        &mut self,
        episode: usize,
        iteration: usize,
        parameter_dim: usize,
        rng: &mut dyn RngCore,
    ) -> Range<usize>;
}

/// Train every parameter in every iteration (Algorithm 2 as printed).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct AllParameters;

impl BlockSchedule for AllParameters {
    fn block(
        &mut self,
        _: usize,
        _: usize,
        parameter_dim: usize,
        _: &mut dyn RngCore,
    ) -> Range<usize> {
        0..parameter_dim
    }
}
