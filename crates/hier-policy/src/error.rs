//! The errors of the checked calls into the tree and the policies.

/// What a checked call of this crate refuses, with the numbers a user needs to find the cause.
///
/// The tree's evaluations ([`BinaryTree::output`](crate::BinaryTree::output),
/// [`BinaryTree::node_outputs`](crate::BinaryTree::node_outputs), ...), its indexing
/// ([`BinaryTree::parameter_index`](crate::BinaryTree::parameter_index)), the Gaussian bases
/// ([`gaussians`](crate::gaussians)) and the checked twins of the policies' evaluations
/// ([`FlatCpgPolicy::checked_psi0`](crate::FlatCpgPolicy::checked_psi0), ...) return it. The
/// policies' `nac::Policy` methods are nac's to check (`checked_log_probability`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PolicyError {
    /// A slice does not have the length the tree or the policy needs.
    #[error("{what} has length {found}, but {expected} was expected")]
    Length {
        /// Which argument.
        what: &'static str,
        /// The length needed.
        expected: usize,
        /// The length passed.
        found: usize,
    },
    /// An entry of an input slice is NaN or infinite.
    #[error("{what}[{index}] = {value} is not finite")]
    NonFinite {
        /// Which argument.
        what: &'static str,
        /// The position of the first bad entry.
        index: usize,
        /// The entry.
        value: f64,
    },
    /// A number of the observation (Lambda, d, nu) is not finite, or an angle is so large
    /// that f64 loses what eq. 29 adds to it ([`MAX_ANGLE`](crate::cpg::MAX_ANGLE)).
    #[error("the CPG observation's {name} = {value:?} {reason}")]
    InvalidObservation {
        /// "Lambda", "d" or "nu".
        name: &'static str,
        /// The value passed.
        value: f64,
        /// What it must satisfy.
        reason: &'static str,
    },
    /// theta^n_i names no node of the tree: layers are 1..=N and layer n has nodes 1..=2^n.
    #[error(
        "node {node} of layer {layer} is not in a tree of height {height} (layers 1..={height}, nodes 1..=2^layer)"
    )]
    NodeOutOfRange {
        /// The layer n.
        layer: usize,
        /// The node i, 1-based.
        node: usize,
        /// The tree height N.
        height: usize,
    },
    /// A layer outside 1..=N.
    #[error("layer {layer} is not in a tree of height {height} (layers 1..={height})")]
    LayerOutOfRange {
        /// The layer n.
        layer: usize,
        /// The tree height N.
        height: usize,
    },
    /// A result overflowed f64: finite inputs whose products (the tree's effective
    /// coefficients, eq. 32, multiply N parameters) leave the range of f64.
    #[error("{what} = {value} is not finite: theta is too large for f64")]
    Overflow {
        /// Which result.
        what: &'static str,
        /// The value computed.
        value: f64,
    },
}

/// `Ok` when `values` has `expected` entries.
pub(crate) fn check_length(
    what: &'static str,
    expected: usize,
    values: usize,
) -> Result<(), PolicyError> {
    if values == expected {
        Ok(())
    } else {
        Err(PolicyError::Length {
            what,
            expected,
            found: values,
        })
    }
}

/// `Ok` when every entry of `values` is finite.
pub(crate) fn check_finite(what: &'static str, values: &[f64]) -> Result<(), PolicyError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(PolicyError::NonFinite {
            what,
            index,
            value: values[index],
        }),
    }
}

/// `Ok(value)` when it is finite, else [`PolicyError::Overflow`] naming `what`.
pub(crate) fn finite_result(what: &'static str, value: f64) -> Result<f64, PolicyError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(PolicyError::Overflow { what, value })
    }
}
