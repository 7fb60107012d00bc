//! The inner loop of Algorithm 2 (lines 14-30): recompute rho and the compatible features of
//! every stored trajectory at the current theta, build the off-policy LSTD-Q(lambda)
//! statistics and solve for [v; eta].

use std::ops::Range;
use std::time::{Duration, Instant};

use lstdq::{
    AdvantageTrajectory, LstdParams, Par, RestartConvention, SolveOptions, StatisticsBuilder,
};

use crate::{NacError, NaturalGradient, Policy, Trajectory};

/// Per-decision weights below this are counted as zero in the effective sample size.
const TINY_WEIGHT: f64 = 1e-150;

/// Reusable buffers and one statistics builder per critic dimension, so that steady-state
/// iterations allocate nothing but the returned estimate.
#[derive(Debug, Clone)]
pub(crate) struct Workspace {
    params: LstdParams,
    solve: SolveOptions,
    par: Par,
    builders: Vec<StatisticsBuilder>,
    features: Vec<f64>,
    log_pi: Vec<f64>,
    rho: Vec<f64>,
    log_weights: Vec<f64>,
}

impl Workspace {
    pub(crate) fn new(params: LstdParams, solve: SolveOptions, par: Par) -> Self {
        Self {
            params,
            solve,
            par,
            builders: Vec::new(),
            features: Vec::new(),
            log_pi: Vec::new(),
            rho: Vec::new(),
            log_weights: Vec::new(),
        }
    }

    fn builder(&mut self, q: usize) -> Result<&mut StatisticsBuilder, lstdq::LstdError> {
        let index = match self.builders.iter().position(|b| b.dim() == q) {
            Some(index) => index,
            None => {
                self.builders
                    .push(StatisticsBuilder::new(q, self.params)?.with_parallelism(self.par));
                self.builders.len() - 1
            }
        };
        Ok(&mut self.builders[index])
    }

    /// Lines 14-30 of Algorithm 2 for the coordinates `block` of theta.
    pub(crate) fn estimate<'a, P: Policy>(
        &mut self,
        policy: &P,
        theta: &[f64],
        block: Range<usize>,
        trajectories: impl Iterator<Item = &'a Trajectory>,
        episode: usize,
        iteration: usize,
    ) -> Result<NaturalGradient, NacError> {
        let p = policy.value_dim();
        let m = block.len();
        let q = p + m;
        let restart = self.params.restart();
        let critic_error = |source| NacError::Critic {
            episode,
            iteration,
            source,
        };
        // Take the builder out so that the buffers can be borrowed alongside it.
        self.builder(q).map_err(critic_error)?;
        let index = self.builders.iter().position(|b| b.dim() == q).unwrap_or(0);
        let mut builder = self.builders.swap_remove(index);
        // Discard anything a previous failed iteration left behind.
        builder.finish();

        let mut recompute_time = Duration::ZERO;
        let mut critic_time = Duration::ZERO;
        let (mut c_sum, mut c_sq) = (0.0, 0.0);
        self.log_weights.clear();
        let result = (|| {
            // Lines 15-18 for every trajectory first, then the critic: the two phases are
            // kept apart because the critic's wide-vector matrix products leave the CPU in a
            // state in which the scalar code of the recomputation runs many times slower
            // (measured: 20x on this machine) when the two are interleaved.
            let clock = Instant::now();
            let trajectories: Vec<&Trajectory> = trajectories.collect();
            let total: usize = trajectories.iter().map(|t| t.len()).sum();
            self.features.resize(total * m, 0.0);
            self.log_pi.resize(total, 0.0);
            self.rho.resize(total, 0.0);
            let mut offset = 0;
            for trajectory in &trajectories {
                let t_len = trajectory.len();
                let features = &mut self.features[offset * m..(offset + t_len) * m];
                let log_pi = &mut self.log_pi[offset..offset + t_len];
                let rho_out = &mut self.rho[offset..offset + t_len];
                // Lines 15-18: pi_theta(a_t | s_t) and grad log pi_theta at the current theta.
                policy.compatible_features_batch(
                    theta,
                    trajectory.encodings(),
                    trajectory.actions(),
                    block.clone(),
                    features,
                    log_pi,
                );
                // Line 16: rho_t = pi / b, from log-probabilities so that tiny probabilities
                // neither underflow nor divide by zero.
                let mut log_weight = 0.0;
                let mut c = 0.0;
                for t in 0..t_len {
                    let log_rho = log_pi[t] - trajectory.behaviour_log_probabilities[t];
                    log_weight += log_rho;
                    let rho = log_rho.exp();
                    rho_out[t] = rho;
                    let g = trajectory.start_weights[t];
                    c = match restart {
                        RestartConvention::Algorithm1Literal if t > 0 => rho * c + g,
                        _ => rho * (c + g),
                    };
                    // A long product of ratios below one decays into subnormal numbers, whose
                    // arithmetic is two orders of magnitude slower; such a weight is zero for
                    // every practical purpose of the effective sample size.
                    if c < TINY_WEIGHT {
                        c = 0.0;
                    }
                    c_sum += c;
                    c_sq += c * c;
                }
                self.log_weights.push(log_weight);
                offset += t_len;
            }
            recompute_time += clock.elapsed();

            // Lines 20-27: the statistics of every trajectory.
            let clock = Instant::now();
            let mut offset = 0;
            for trajectory in &trajectories {
                let t_len = trajectory.len();
                let view = AdvantageTrajectory::new(
                    p,
                    trajectory.value_features(),
                    m,
                    &self.features[offset * m..(offset + t_len) * m],
                    trajectory.rewards(),
                    trajectory.end(),
                )
                .with_rho(&self.rho[offset..offset + t_len])
                .with_start_weights(trajectory.start_weights());
                builder.add_advantage(&view).map_err(critic_error)?;
                offset += t_len;
            }
            critic_time += clock.elapsed();
            if self.log_weights.is_empty() {
                return Err(NacError::NoTrajectories);
            }
            let clock = Instant::now();
            let statistics = builder.finish();
            let solution = statistics.solve_with(&self.solve).map_err(critic_error)?;
            critic_time += clock.elapsed();
            let (v, eta) = solution.w.split_at(p);
            Ok(NaturalGradient {
                block: block.clone(),
                eta: eta.to_vec(),
                value_weights: v.to_vec(),
                condition: solution.condition,
                effective_trajectories: kish_from_logs(&self.log_weights),
                effective_steps: if c_sq > 0.0 {
                    c_sum * c_sum / c_sq
                } else {
                    0.0
                },
                recompute_time,
                critic_time,
            })
        })();
        self.builders.push(builder);
        result
    }
}

/// Kish's effective sample size (sum w)^2 / sum w^2 of weights given by their logarithms,
/// computed relative to the largest so that no weight overflows.
pub(crate) fn kish_from_logs(log_weights: &[f64]) -> f64 {
    let max = log_weights
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    if !max.is_finite() {
        return 0.0;
    }
    let (mut sum, mut sq) = (0.0, 0.0);
    for &lw in log_weights {
        let w = (lw - max).exp();
        sum += w;
        sq += w * w;
    }
    sum * sum / sq
}

#[cfg(test)]
mod tests {
    use super::kish_from_logs;

    #[test]
    fn kish_effective_sample_size() {
        assert!((kish_from_logs(&[0.0, 0.0, 0.0, 0.0]) - 4.0).abs() < 1e-12);
        // Weights 1 and 3: 16 / 10.
        assert!((kish_from_logs(&[0.0, 3f64.ln()]) - 1.6).abs() < 1e-12);
        // Enormous weights do not overflow: one dominates.
        assert!((kish_from_logs(&[2000.0, 0.0]) - 1.0).abs() < 1e-12);
    }
}
