//! The [`Action`] trait: what a policy's actions are, discrete indices or real vectors.

use std::fmt::Debug;

/// An action a_t as the learners store and hand it to an [`Environment`](crate::Environment):
/// `usize` for a policy over the discrete actions `0..action_count()`, `Vec<f64>` for a
/// policy over real vectors of length `action_count()` (a continuous action, such as the
/// torques of a pendulum).
///
/// The two kinds differ in what pi(a | s) means: a probability (at most one) for discrete
/// actions, a density (which may exceed one, so that log pi may be positive) for continuous
/// ones. The importance weights rho_t = pi_theta(a_t | s_t) / b(a_t | s_t) are ratios of
/// the same kind in both cases, so Algorithm 2 needs nothing else.
pub trait Action: Clone + Debug + PartialEq + Send + Sync + 'static {
    /// True for discrete actions, whose log pi is a log-probability (at most zero, up to
    /// rounding), false for densities.
    const DISCRETE: bool;

    /// Checks that the action belongs to a policy with `action_count` actions (discrete) or
    /// action dimension `action_count` (continuous: that length, every entry finite); the
    /// reason is a sentence naming the value.
    fn check(&self, action_count: usize) -> Result<(), String>;

    /// The action for error messages.
    fn describe(&self) -> String {
        format!("{self:?}")
    }
}

impl Action for usize {
    const DISCRETE: bool = true;

    fn check(&self, action_count: usize) -> Result<(), String> {
        if *self < action_count {
            Ok(())
        } else {
            Err(format!("action {self} is outside 0..{action_count}"))
        }
    }

    fn describe(&self) -> String {
        self.to_string()
    }
}

impl Action for Vec<f64> {
    const DISCRETE: bool = false;

    fn check(&self, action_count: usize) -> Result<(), String> {
        if self.len() != action_count {
            return Err(format!(
                "the action has {} entries, but the policy's actions have {action_count}",
                self.len()
            ));
        }
        match self.iter().position(|a| !a.is_finite()) {
            Some(i) => Err(format!("action entry {i} is {}, not finite", self[i])),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discrete_actions_lie_below_the_count() {
        assert!(1usize.check(2).is_ok());
        assert!(2usize.check(2).unwrap_err().contains("outside 0..2"));
    }

    #[test]
    fn continuous_actions_have_the_dimension_and_are_finite() {
        assert!(vec![0.5, -1.0].check(2).is_ok());
        assert!(vec![0.5].check(2).unwrap_err().contains("1 entries"));
        assert!(
            vec![0.5, f64::NAN]
                .check(2)
                .unwrap_err()
                .contains("entry 1")
        );
    }
}
