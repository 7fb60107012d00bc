//! A hierarchical policy's impulse probability with hier-policy alone: the binary tree of
//! eq. 31-32 against the flat 32-leaf policy of eq. 33 given the tree's effective leaf
//! coefficients Theta_i (eq. 32), which must agree, since Psi^0 = sum_i Theta_i Psi^N_i.

use hier_policy::{CpgObservation, FlatCpgPolicy, HierarchicalCpgPolicy, cpg};

fn main() {
    let s = CpgObservation {
        lambda: 1.5,
        d: 0.4,
        nu: 0.3,
    };
    let policy = HierarchicalCpgPolicy::new();
    let mut theta = policy.initial_theta([12.0, -12.0]);
    // Lower layers away from their neutral gain of one, so that every layer counts.
    for (i, t) in theta.iter_mut().enumerate().skip(2) {
        *t = 1.0 + 0.01 * (i % 7) as f64;
    }
    let p_tree = cpg::impulse_probability(policy.psi0(&theta, &s), s.lambda);
    let tree = policy.tree();
    let mut leaves = vec![0.0; tree.leaf_count()];
    tree.effective_coefficients(&theta, &mut leaves);
    let p_flat = FlatCpgPolicy::thirty_two().impulse_probability(&leaves, &s);
    println!(
        "hier-policy alone: {} tree parameters, impulse probability {p_tree:.9}, flat with the \
         tree's leaf coefficients {p_flat:.9}",
        theta.len()
    );
    assert_eq!(theta.len(), 62);
    assert!((0.0..=1.0).contains(&p_tree));
    assert!((p_tree - p_flat).abs() <= 1e-12 * p_tree.max(1e-300));
}
