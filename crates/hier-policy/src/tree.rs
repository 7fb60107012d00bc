//! The binary-tree policy parameterisation of section 3.2 (eq. 22-24, 31-32).
//!
//! A tree of height N has 2^n nodes on layer n = 1..N with one parameter theta^n_i each
//! (i = 1..2^n), 2^{N+1} - 2 parameters in all, and 2^N leaves whose outputs Psi^N_i are given
//! basis values. Node outputs add the weighted outputs of their two children (eq. 23),
//!
//! Psi^n_i = theta^{n+1}_{2i-1} Psi^{n+1}_{2i-1} + theta^{n+1}_{2i} Psi^{n+1}_{2i},
//!
//! and the policy output is Psi^0 = theta^1_1 Psi^1_1 + theta^1_2 Psi^1_2. For every layer n,
//! Psi^0 = sum_i theta^n_i psi^n_i (eq. 22) with the layer-n basis (eq. 24)
//!
//! psi^n_i = Psi^n_i prod_{m=1}^{n-1} theta^{n-m}_{zeta_m(i)},
//!
//! where zeta_m(i) is the index of node i's ancestor m layers up, and
//! Psi^0 = sum_i Theta_i Psi^N_i with Theta_i = prod_{m=0}^{N-1} theta^{N-m}_{zeta_m(i)} (eq. 32).
//! Because Psi^0 is linear in each layer's parameters with coefficients psi^n, the derivative
//! d Psi^0 / d theta^n_i is exactly psi^n_i: training layer n with psi^n as the basis is
//! gradient-exact.
//!
//! Layout: the parameters lie in one vector, layer by layer from the top: layer n occupies
//! [`BinaryTree::layer_range`]`(n)` = 2^n - 2 .. 2^{n+1} - 2, node i at 2^n - 2 + (i - 1).
//! Node outputs use the heap layout: Psi^0 at 0, Psi^n_i at 2^n - 1 + (i - 1), i.e. one past
//! the node's parameter.

use std::ops::Range;

use crate::PolicyError;
use crate::error::{check_finite, check_length};

/// The largest supported height (2^16 leaves).
pub const MAX_HEIGHT: usize = 16;

/// A binary tree of height N (section 3.2, Fig. 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BinaryTree {
    height: usize,
}

/// A tree height outside 1..=[`MAX_HEIGHT`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("tree height {height} is outside 1..={max}", max = MAX_HEIGHT)]
pub struct TreeHeightError {
    /// The height requested.
    pub height: usize,
}

/// zeta_j(i) of eq. 24 (1-based, as in the paper): zeta_0(i) = i and
/// zeta_j(i) = floor((zeta_{j-1}(i) + 1) / 2), the index of node i's ancestor j layers up.
///
/// In closed form, zeta_j(i) = ceil(i / 2^j): each step rounds a halving up, and
/// ceil(ceil(i / a) / b) = ceil(i / (a b)). So the cost does not grow with j; beyond 63 halvings
/// every index i >= 1 has reached the root's child 1. zeta_j(0) = 0 for every j (0 is no node).
pub fn zeta(j: usize, i: usize) -> usize {
    if j >= usize::BITS as usize {
        usize::from(i > 0)
    } else {
        i.div_ceil(1 << j)
    }
}

impl BinaryTree {
    /// A tree of height N = `height`, 1 <= N <= 16.
    pub fn new(height: usize) -> Result<Self, TreeHeightError> {
        if (1..=MAX_HEIGHT).contains(&height) {
            Ok(Self { height })
        } else {
            Err(TreeHeightError { height })
        }
    }

    /// N.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The number of leaves 2^N.
    pub fn leaf_count(&self) -> usize {
        1 << self.height
    }

    /// The number of parameters 2 + 4 + ... + 2^N = 2^{N+1} - 2.
    pub fn parameter_count(&self) -> usize {
        (2 << self.height) - 2
    }

    /// The number of node outputs Psi^0 .. Psi^N, 2^{N+1} - 1.
    pub fn node_count(&self) -> usize {
        (2 << self.height) - 1
    }

    /// Where layer n (1..=N) lies in the parameter vector: 2^n - 2 .. 2^{n+1} - 2.
    /// Returns an empty range for n outside 1..=N.
    pub fn layer_range(&self, n: usize) -> Range<usize> {
        if (1..=self.height).contains(&n) {
            (1 << n) - 2..(2 << n) - 2
        } else {
            0..0
        }
    }

    /// The layer whose parameters are exactly `range`, if any.
    pub fn layer_of(&self, range: &Range<usize>) -> Option<usize> {
        (1..=self.height).find(|&n| self.layer_range(n) == *range)
    }

    /// The position of theta^n_i (1-based i) in the parameter vector, 2^n - 2 + (i - 1).
    ///
    /// Errors: [`PolicyError::NodeOutOfRange`] unless 1 <= n <= N and 1 <= i <= 2^n.
    pub fn parameter_index(&self, n: usize, i: usize) -> Result<usize, PolicyError> {
        if !(1..=self.height).contains(&n) || !(1..=1usize << n).contains(&i) {
            return Err(PolicyError::NodeOutOfRange {
                layer: n,
                node: i,
                height: self.height,
            });
        }
        Ok((1 << n) - 2 + (i - 1))
    }

    /// Node outputs Psi^n_i for every layer n = 0..N (eq. 23), heap layout (Psi^0 first,
    /// the leaves Psi^N = `leaves` last).
    ///
    /// `theta` has [`BinaryTree::parameter_count`] entries, `leaves`
    /// [`BinaryTree::leaf_count`] and `out` [`BinaryTree::node_count`]; otherwise
    /// [`PolicyError::Length`]. A non-finite input is [`PolicyError::NonFinite`], an output
    /// that overflows [`PolicyError::Overflow`] (then `out` holds the unchecked outputs).
    pub fn node_outputs(
        &self,
        theta: &[f64],
        leaves: &[f64],
        out: &mut [f64],
    ) -> Result<(), PolicyError> {
        self.check_theta_and_leaves(theta, leaves)?;
        check_length("the node outputs' buffer", self.node_count(), out.len())?;
        self.write_node_outputs(theta, leaves, out);
        check_outputs("a node output Psi^n_i", out)
    }

    /// [`BinaryTree::node_outputs`] for lengths the caller has checked (the policies' batch
    /// loops call it once per step).
    pub(crate) fn write_node_outputs(&self, theta: &[f64], leaves: &[f64], out: &mut [f64]) {
        let first_leaf = self.leaf_count() - 1;
        out[first_leaf..].copy_from_slice(&leaves[..self.leaf_count()]);
        for k in (0..first_leaf).rev() {
            out[k] = theta[2 * k] * out[2 * k + 1] + theta[2 * k + 1] * out[2 * k + 2];
        }
    }

    /// The ancestor products prod_{m=1}^{n-1} theta^{n-m}_{zeta_m(i)} of eq. 24 for every
    /// node, in the parameter layout (one per parameter): 1 on layer 1.
    ///
    /// `theta` and `out` have [`BinaryTree::parameter_count`] entries; errors as
    /// [`BinaryTree::node_outputs`].
    pub fn ancestor_products(&self, theta: &[f64], out: &mut [f64]) -> Result<(), PolicyError> {
        self.check_theta(theta)?;
        check_length(
            "the ancestor products' buffer",
            self.parameter_count(),
            out.len(),
        )?;
        self.write_ancestor_products(theta, out);
        check_outputs("an ancestor product", out)
    }

    /// [`BinaryTree::ancestor_products`] for lengths the caller has checked.
    pub(crate) fn write_ancestor_products(&self, theta: &[f64], out: &mut [f64]) {
        out[..2].fill(1.0);
        for j in 2..self.parameter_count() {
            // The node at parameter j is heap node j + 1; its parent is heap node j / 2,
            // i.e. parameter j / 2 - 1.
            let parent = j / 2 - 1;
            out[j] = out[parent] * theta[parent];
        }
    }

    /// The layer-n basis psi^n_i, i = 1..2^n (eq. 24), written into `out` (2^n entries).
    ///
    /// Errors: [`PolicyError::LayerOutOfRange`] unless 1 <= n <= N, otherwise as
    /// [`BinaryTree::node_outputs`].
    pub fn layer_basis(
        &self,
        theta: &[f64],
        leaves: &[f64],
        n: usize,
        out: &mut [f64],
    ) -> Result<(), PolicyError> {
        if !(1..=self.height).contains(&n) {
            return Err(PolicyError::LayerOutOfRange {
                layer: n,
                height: self.height,
            });
        }
        self.check_theta_and_leaves(theta, leaves)?;
        check_length("the layer basis' buffer", 1 << n, out.len())?;
        let mut nodes = vec![0.0; self.node_count()];
        let mut ancestors = vec![0.0; self.parameter_count()];
        self.write_node_outputs(theta, leaves, &mut nodes);
        self.write_ancestor_products(theta, &mut ancestors);
        for (slot, j) in out.iter_mut().zip(self.layer_range(n)) {
            *slot = ancestors[j] * nodes[j + 1];
        }
        check_outputs("a basis value psi^n_i", out)
    }

    /// The effective leaf coefficients Theta_i = prod_{m=0}^{N-1} theta^{N-m}_{zeta_m(i)}
    /// (eq. 32), written into `out` (2^N entries).
    ///
    /// Unchecked beyond the lengths, for callers that hold a theta they checked (the
    /// diagnostics of a learning run): [`BinaryTree::checked_effective_coefficients`] also
    /// refuses non-finite parameters and coefficients that overflow.
    ///
    /// # Panics
    ///
    /// When `theta` does not have [`BinaryTree::parameter_count`] entries or `out` not
    /// [`BinaryTree::leaf_count`].
    pub fn effective_coefficients(&self, theta: &[f64], out: &mut [f64]) {
        assert!(
            theta.len() == self.parameter_count() && out.len() == self.leaf_count(),
            "BinaryTree::effective_coefficients called with theta of length {} and out of length {}, but the tree of height {} has {} parameters and {} leaves",
            theta.len(),
            out.len(),
            self.height,
            self.parameter_count(),
            self.leaf_count()
        );
        self.write_effective_coefficients(theta, out);
    }

    /// [`BinaryTree::effective_coefficients`] with every check: lengths
    /// ([`PolicyError::Length`]), finite parameters ([`PolicyError::NonFinite`]) and finite
    /// coefficients ([`PolicyError::Overflow`]: a product of N parameters left f64).
    pub fn checked_effective_coefficients(
        &self,
        theta: &[f64],
        out: &mut [f64],
    ) -> Result<(), PolicyError> {
        self.check_theta(theta)?;
        check_length("the coefficients' buffer", self.leaf_count(), out.len())?;
        self.write_effective_coefficients(theta, out);
        check_outputs("an effective coefficient Theta_i", out)
    }

    /// [`BinaryTree::effective_coefficients`] for lengths the caller has checked.
    pub(crate) fn write_effective_coefficients(&self, theta: &[f64], out: &mut [f64]) {
        let mut ancestors = vec![0.0; self.parameter_count()];
        self.write_ancestor_products(theta, &mut ancestors);
        for (slot, j) in out.iter_mut().zip(self.layer_range(self.height)) {
            *slot = ancestors[j] * theta[j];
        }
    }

    /// The policy output Psi^0 = sum_i Theta_i Psi^N_i (eq. 31).
    ///
    /// Errors as [`BinaryTree::node_outputs`]; [`PolicyError::Overflow`] when Psi^0 or a
    /// coefficient Theta_i is not finite.
    pub fn output(&self, theta: &[f64], leaves: &[f64]) -> Result<f64, PolicyError> {
        self.check_theta_and_leaves(theta, leaves)?;
        let mut coefficients = vec![0.0; self.leaf_count()];
        self.write_effective_coefficients(theta, &mut coefficients);
        check_outputs("an effective coefficient Theta_i", &coefficients)?;
        let psi0 = coefficients.iter().zip(leaves).map(|(c, x)| c * x).sum();
        crate::error::finite_result("Psi^0", psi0)
    }

    fn check_theta(&self, theta: &[f64]) -> Result<(), PolicyError> {
        check_length("theta", self.parameter_count(), theta.len())?;
        check_finite("theta", theta)
    }

    fn check_theta_and_leaves(&self, theta: &[f64], leaves: &[f64]) -> Result<(), PolicyError> {
        self.check_theta(theta)?;
        check_length("leaves", self.leaf_count(), leaves.len())?;
        check_finite("leaves", leaves)
    }

    /// Parameters with layer 1 set to `top` and every lower layer set to one: then every
    /// Theta_i equals its layer-1 ancestor's parameter, so the tree starts as the
    /// two-parameter "wall on the left / wall on the right" policy and each lower layer starts
    /// as a neutral gain. (The paper does not give its initial tree parameters.)
    pub fn initial_parameters(&self, top: [f64; 2]) -> Vec<f64> {
        let mut theta = vec![1.0; self.parameter_count()];
        theta[..2].copy_from_slice(&top);
        theta
    }
}

/// [`PolicyError::Overflow`] naming `what` for the first non-finite entry of `out`.
fn check_outputs(what: &'static str, out: &[f64]) -> Result<(), PolicyError> {
    match out.iter().find(|v| !v.is_finite()) {
        None => Ok(()),
        Some(&value) => Err(PolicyError::Overflow { what, value }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn zeta_against_hand_computed_cases() {
        // zeta_1 halves upwards: 1, 2 -> 1; 3, 4 -> 2; 31, 32 -> 16.
        assert_eq!(
            [zeta(1, 1), zeta(1, 2), zeta(1, 3), zeta(1, 4)],
            [1, 1, 2, 2]
        );
        assert_eq!([zeta(1, 31), zeta(1, 32)], [16, 16]);
        assert_eq!(zeta(0, 17), 17);
        // 17 -> 9 -> 5 -> 3 -> 2: leaf 17 lies under the right node of layer 1.
        assert_eq!(
            [zeta(1, 17), zeta(2, 17), zeta(3, 17), zeta(4, 17)],
            [9, 5, 3, 2]
        );
        // 16 -> 8 -> 4 -> 2 -> 1 and 32 -> 16 -> 8 -> 4 -> 2.
        assert_eq!(zeta(4, 16), 1);
        assert_eq!([zeta(2, 32), zeta(3, 32), zeta(4, 32)], [8, 4, 2]);
        // 11 -> 6 -> 3 -> 2 -> 1.
        assert_eq!(
            [zeta(1, 11), zeta(2, 11), zeta(3, 11), zeta(4, 11)],
            [6, 3, 2, 1]
        );
    }

    /// The closed form against the recursion of eq. 24 as written, one halving at a time, for
    /// every j up to past the width of usize and indices up to its end.
    #[test]
    fn zeta_in_closed_form_is_the_recursion() {
        let recursion = |j: usize, i: usize| (0..j).fold(i, |index, _| index.div_ceil(2));
        let indices = [0, 1, 2, 3, 7, 17, 32, 1 << 40, (1 << 63) + 1, usize::MAX];
        for j in 0..70 {
            for i in indices {
                assert_eq!(zeta(j, i), recursion(j, i), "zeta_{j}({i})");
            }
        }
        assert_eq!(zeta(usize::MAX, 7), 1);
    }

    #[test]
    fn layout_of_a_height_five_tree() {
        let tree = BinaryTree::new(5).unwrap();
        assert_eq!(tree.parameter_count(), 62);
        assert_eq!(tree.layer_range(1), 0..2);
        assert_eq!(tree.layer_range(2), 2..6);
        assert_eq!(tree.layer_range(5), 30..62);
        assert_eq!(tree.parameter_index(3, 1), Ok(6));
        assert_eq!(tree.layer_of(&(14..30)), Some(4));
        assert_eq!(tree.layer_of(&(0..62)), None);
        assert!(BinaryTree::new(0).is_err() && BinaryTree::new(17).is_err());
    }

    /// Eq. 32 written literally with the paper's 1-based zeta, independently of the heap code.
    fn theta_eq_32(tree: &BinaryTree, theta: &[f64], i: usize) -> f64 {
        let n = tree.height();
        (0..n)
            .map(|m| theta[tree.parameter_index(n - m, zeta(m, i)).unwrap()])
            .product()
    }

    /// Eq. 23 written literally, recursively.
    fn node_eq_23(tree: &BinaryTree, theta: &[f64], leaves: &[f64], n: usize, i: usize) -> f64 {
        if n == tree.height() {
            return leaves[i - 1];
        }
        theta[tree.parameter_index(n + 1, 2 * i - 1).unwrap()]
            * node_eq_23(tree, theta, leaves, n + 1, 2 * i - 1)
            + theta[tree.parameter_index(n + 1, 2 * i).unwrap()]
                * node_eq_23(tree, theta, leaves, n + 1, 2 * i)
    }

    #[test]
    fn every_layer_gives_the_same_output_and_it_equals_the_effective_leaf_sum() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for height in 1..=6 {
            let tree = BinaryTree::new(height).unwrap();
            let theta: Vec<f64> = (0..tree.parameter_count())
                .map(|_| rng.random_range(-2.0..2.0))
                .collect();
            let leaves: Vec<f64> = (0..tree.leaf_count()).map(|_| rng.random()).collect();
            let mut coefficients = vec![0.0; tree.leaf_count()];
            tree.effective_coefficients(&theta, &mut coefficients);
            for i in 1..=tree.leaf_count() {
                let literal = theta_eq_32(&tree, &theta, i);
                assert!((coefficients[i - 1] - literal).abs() < 1e-12 * (1.0 + literal.abs()));
            }
            let psi0: f64 = coefficients.iter().zip(&leaves).map(|(c, x)| c * x).sum();
            assert!((tree.output(&theta, &leaves).unwrap() - psi0).abs() < 1e-12);
            let root = node_eq_23(&tree, &theta, &leaves, 0, 1);
            assert!(
                (root - psi0).abs() < 1e-10 * (1.0 + psi0.abs()),
                "height {height}"
            );
            let mut nodes = vec![0.0; tree.node_count()];
            tree.node_outputs(&theta, &leaves, &mut nodes).unwrap();
            assert!((nodes[0] - psi0).abs() < 1e-10 * (1.0 + psi0.abs()));
            for n in 1..=height {
                let mut basis = vec![0.0; 1 << n];
                tree.layer_basis(&theta, &leaves, n, &mut basis).unwrap();
                let layer = &theta[tree.layer_range(n)];
                let through_layer: f64 = layer.iter().zip(&basis).map(|(t, b)| t * b).sum();
                assert!(
                    (through_layer - psi0).abs() < 1e-10 * (1.0 + psi0.abs()),
                    "height {height}, layer {n}: {through_layer} vs {psi0}"
                );
                // And the node outputs agree with eq. 23 written recursively.
                for i in 1..=(1 << n) {
                    let literal = node_eq_23(&tree, &theta, &leaves, n, i);
                    let k = tree.parameter_index(n, i).unwrap() + 1;
                    assert!((nodes[k] - literal).abs() < 1e-10 * (1.0 + literal.abs()));
                }
            }
        }
    }

    #[test]
    fn layer_basis_is_the_derivative_of_the_output() {
        // Psi^0 is linear in each parameter, so a central difference is exact up to rounding.
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let tree = BinaryTree::new(5).unwrap();
        let theta: Vec<f64> = (0..62).map(|_| rng.random_range(-2.0..2.0)).collect();
        let leaves: Vec<f64> = (0..32).map(|_| rng.random()).collect();
        for n in 1..=5 {
            let mut basis = vec![0.0; 1 << n];
            tree.layer_basis(&theta, &leaves, n, &mut basis).unwrap();
            for (i, j) in tree.layer_range(n).enumerate() {
                let (mut plus, mut minus) = (theta.clone(), theta.clone());
                plus[j] += 1e-3;
                minus[j] -= 1e-3;
                let numeric = (tree.output(&plus, &leaves).unwrap()
                    - tree.output(&minus, &leaves).unwrap())
                    / 2e-3;
                assert!(
                    (numeric - basis[i]).abs() < 1e-9,
                    "layer {n}, node {}",
                    i + 1
                );
            }
        }
    }

    #[test]
    fn initial_parameters_reduce_to_the_top_layer() {
        let tree = BinaryTree::new(5).unwrap();
        let theta = tree.initial_parameters([-3.0, -7.0]);
        let mut coefficients = vec![0.0; 32];
        tree.effective_coefficients(&theta, &mut coefficients);
        assert!(coefficients[..16].iter().all(|&c| c == -3.0));
        assert!(coefficients[16..].iter().all(|&c| c == -7.0));
    }
}
