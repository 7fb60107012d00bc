//! The library edges: the tree, the bases, the release schedule and the CPG policies refuse
//! what they cannot evaluate (a slice of the wrong length, a node that does not exist, an
//! action outside {0, 1}, a non-finite or huge observation, products that overflow, a
//! schedule whose exponents leave f64) instead of returning a number, and nothing hangs.
//! The unchecked methods that stay (the `nac::Policy` fast path, and `psi0`,
//! `impulse_probability` and `effective_coefficients`, which the layers above call with a
//! theta they checked) panic with a message on a wrong length and have checked twins. The
//! named tests are the cases `docs/reliability.md` lists; the property tests at the end draw
//! values from the whole range of f64 and lengths around the right ones for every public
//! function of the crate.

use std::panic::{AssertUnwindSafe, catch_unwind};

use hier_policy::{
    BinaryTree, CpgObservation, FlatCpgPolicy, HierarchicalCpgPolicy, LayerRelease, PolicyError,
    ReleaseError, cpg, gaussians, zeta,
};
use nac::{BlockSchedule, NacError, Policy};
use off_nac_tests::seeded_config;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn observation() -> CpgObservation {
    CpgObservation {
        lambda: 1.5,
        d: 0.3,
        nu: 1.0,
    }
}

fn encoding<P: Policy<Observation = CpgObservation>>(p: &P) -> Vec<f64> {
    let mut e = vec![0.0; p.encoding_dim()];
    p.encode(&observation(), &mut e);
    e
}

fn tree() -> BinaryTree {
    BinaryTree::new(5).unwrap()
}

/// One call of an unchecked method, for a list of them.
type Call<'a> = Box<dyn FnOnce() + 'a>;

/// Whether `f` panics with a message that contains `expected`.
fn panics_with(expected: &str, f: impl FnOnce()) -> bool {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(()) => false,
        Err(payload) => {
            let message = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            message.contains(expected)
        }
    }
}

#[test]
fn checked_calls_refuse_short_theta_and_foreign_actions() {
    let p = FlatCpgPolicy::four();
    let e = encoding(&p);
    assert!(p.checked_log_probability(&[0.5; 4], &e, &1).is_ok());
    for (theta, action) in [(&[0.5, 0.5][..], 1), (&[0.5; 4][..], 7), (&[0.5; 5][..], 0)] {
        match p.checked_log_probability(theta, &e, &action) {
            Err(NacError::PolicyCall { .. } | NacError::PolicyAction { .. }) => {}
            other => panic!("{theta:?}, {action}: {other:?}"),
        }
    }
    let h = HierarchicalCpgPolicy::new();
    let e = encoding(&h);
    let theta = h.initial_theta([0.5, -0.5]);
    assert!(h.checked_log_probability(&theta, &e, &0).is_ok());
    assert!(matches!(
        h.checked_log_probability(&theta[..3], &e, &0),
        Err(NacError::PolicyCall { .. })
    ));
}

/// The unchecked method gives an action outside {0, 1} probability zero, as the `Policy`
/// trait documents for impossible actions, instead of the probability of action 0.
#[test]
fn a_foreign_action_has_probability_zero() {
    let p = FlatCpgPolicy::four();
    let e = encoding(&p);
    assert_eq!(p.log_probability(&[0.5; 4], &e, &7), f64::NEG_INFINITY);
    let total: f64 = (0..2)
        .map(|a| p.log_probability(&[0.5; 4], &e, &a).exp())
        .sum();
    assert!((total - 1.0).abs() < 1e-12);
}

/// The unchecked method's contract (a theta of another length is a programmer error) is
/// enforced loudly instead of reading 2 of the 4 parameters.
#[test]
#[should_panic(expected = "FlatCpgPolicy called with theta of length 2")]
fn the_unchecked_method_does_not_read_a_short_theta() {
    let p = FlatCpgPolicy::four();
    let e = encoding(&p);
    p.log_probability(&[0.5, 0.5], &e, &1);
}

/// The other unchecked methods of both policies, each with one slice of the wrong length:
/// they read part of theta or of the encoding, left part of a buffer as it was, or panicked
/// with an index message; now each panics naming what it was called with.
#[test]
fn every_unchecked_method_refuses_a_wrong_length_loudly() {
    let f = FlatCpgPolicy::four();
    let e = encoding(&f);
    let h = HierarchicalCpgPolicy::new();
    let eh = encoding(&h);
    let theta = h.initial_theta([0.5, -0.5]);
    let cases: Vec<(&str, Call<'_>)> = vec![
        (
            "FlatCpgPolicy::compatible_features called with block 0..4 and 2",
            Box::new(|| {
                f.compatible_features(&[0.5; 4], &e, &1, 0..4, &mut [0.0; 2]);
            }),
        ),
        (
            "FlatCpgPolicy::compatible_features called with block 2..6",
            Box::new(|| {
                f.compatible_features(&[0.5; 4], &e, &1, 2..6, &mut [0.0; 4]);
            }),
        ),
        (
            "FlatCpgPolicy::encode called with a buffer of length 8",
            Box::new(|| f.encode(&observation(), &mut [0.0; 8])),
        ),
        (
            "FlatCpgPolicy::value_features called with a buffer of length 2",
            Box::new(|| f.value_features(&observation(), &mut [0.0; 2])),
        ),
        (
            "FlatCpgPolicy called with theta of length 6",
            Box::new(|| {
                f.psi0(&[-5.0; 6], &observation());
            }),
        ),
        (
            "FlatCpgPolicy called with theta of length 2",
            Box::new(|| {
                f.impulse_probability(&[-5.0; 2], &observation());
            }),
        ),
        (
            "HierarchicalCpgPolicy called with theta of length 10",
            Box::new(|| {
                h.log_probability(&[0.5; 10], &eh, &1);
            }),
        ),
        (
            "HierarchicalCpgPolicy called with theta of length 100",
            Box::new(|| {
                h.log_probability(&[0.5; 100], &eh, &1);
            }),
        ),
        (
            "an encoding of length 40",
            Box::new(|| {
                h.log_probability(&theta, &[0.5; 40], &1);
            }),
        ),
        (
            "HierarchicalCpgPolicy batch called with inconsistent lengths: theta 100",
            Box::new(|| {
                h.compatible_features_batch(
                    &[0.5; 100],
                    &eh,
                    &[1],
                    0..3,
                    &mut [0.0; 3],
                    &mut [0.0],
                );
            }),
        ),
        (
            "HierarchicalCpgPolicy batch called with inconsistent lengths",
            Box::new(|| {
                h.compatible_features(&theta, &eh, &1, 60..64, &mut [0.0; 4]);
            }),
        ),
        (
            "HierarchicalCpgPolicy batch called with inconsistent lengths",
            Box::new(|| h.log_probabilities(&theta, &eh, &[1, 0], &mut [0.0; 2])),
        ),
        (
            "HierarchicalCpgPolicy::encode called with a buffer of length 30",
            Box::new(|| h.encode(&observation(), &mut [0.0; 30])),
        ),
        (
            "HierarchicalCpgPolicy called with theta of length 3",
            Box::new(|| {
                h.psi0(&[1.0; 3], &observation());
            }),
        ),
        (
            "BinaryTree::effective_coefficients called with theta of length 62 and out of length 3",
            Box::new(|| tree().effective_coefficients(&theta, &mut [0.0; 3])),
        ),
        (
            "BinaryTree::effective_coefficients called with theta of length 10",
            Box::new(|| tree().effective_coefficients(&theta[..10], &mut [0.0; 32])),
        ),
    ];
    for (expected, call) in cases {
        assert!(panics_with(expected, call), "no panic with {expected:?}");
    }
}

#[test]
fn non_finite_and_huge_observations_are_refused() {
    let p = FlatCpgPolicy::thirty_two();
    let nan = CpgObservation {
        lambda: f64::NAN,
        ..observation()
    };
    let far = CpgObservation {
        d: f64::INFINITY,
        ..observation()
    };
    let minus = CpgObservation {
        nu: f64::NEG_INFINITY,
        ..observation()
    };
    // Lambda = 1e300: Lambda - 1.5 rounds to Lambda, and eq. 29's offset is lost.
    let huge = CpgObservation {
        lambda: 1e300,
        ..observation()
    };
    let huge_nu = CpgObservation {
        nu: -1e10,
        ..observation()
    };
    for o in [nan, far, minus, huge, huge_nu] {
        assert!(p.check_observation(&o).is_err(), "{o:?}");
        assert!(HierarchicalCpgPolicy::new().check_observation(&o).is_err());
        assert!(matches!(
            o.validate(),
            Err(PolicyError::InvalidObservation { .. })
        ));
    }
    // Up to a billion turns, and a d of any finite size, are accepted.
    let ok = CpgObservation {
        lambda: -cpg::MAX_ANGLE,
        d: 1e300,
        nu: cpg::MAX_ANGLE,
    };
    assert_eq!(ok.validate(), Ok(()));
}

/// The tree's evaluations with the cases of `docs/reliability.md`: node_outputs with 3
/// leaves and output with a theta of 10 panicked; output with 3 leaves or a theta of 70, and
/// layer_basis of a layer outside 1..=5, returned partial sums or left the buffer as it was.
#[test]
fn the_tree_refuses_wrong_lengths_and_layers() {
    let t = tree();
    let theta = t.initial_parameters([0.5, -0.5]);
    let leaves = [1.0 / 32.0; 32];
    let length = |r: Result<(), PolicyError>, what: &str, found: usize| match r {
        Err(PolicyError::Length {
            what: w, found: f, ..
        }) => {
            assert_eq!((w, f), (what, found))
        }
        other => panic!("{what} {found}: {other:?}"),
    };
    length(
        t.node_outputs(&theta, &[1.0; 3], &mut [0.0; 63]),
        "leaves",
        3,
    );
    length(t.output(&theta[..10], &leaves).map(|_| ()), "theta", 10);
    length(t.output(&[1.0; 70], &leaves).map(|_| ()), "theta", 70);
    length(t.output(&theta, &[1.0; 3]).map(|_| ()), "leaves", 3);
    length(
        t.ancestor_products(&theta, &mut [0.0; 1]),
        "the ancestor products' buffer",
        1,
    );
    length(
        t.layer_basis(&theta, &leaves, 2, &mut [0.0; 2]),
        "the layer basis' buffer",
        2,
    );
    length(
        t.checked_effective_coefficients(&theta, &mut [0.0; 40]),
        "the coefficients' buffer",
        40,
    );
    for n in [0, 6, usize::MAX] {
        assert_eq!(
            t.layer_basis(&theta, &leaves, n, &mut [0.0; 4]),
            Err(PolicyError::LayerOutOfRange {
                layer: n,
                height: 5
            })
        );
    }
    // Finite parameters whose products along a path leave f64, and a NaN parameter.
    assert!(matches!(
        t.output(&[1e100; 62], &leaves),
        Err(PolicyError::Overflow { .. })
    ));
    let mut nan = theta.clone();
    nan[7] = f64::NAN;
    assert!(matches!(
        t.node_outputs(&nan, &leaves, &mut [0.0; 63]),
        Err(PolicyError::NonFinite {
            what: "theta",
            index: 7,
            ..
        })
    ));
    // And the right lengths give the numbers.
    assert_eq!(t.output(&theta, &leaves), Ok(0.0));
}

/// parameter_index(0, 0) wrapped to 2^64 - 2 and parameter_index(6, 1) on a height-5 tree
/// pointed one past the end of theta.
#[test]
fn the_tree_refuses_nodes_that_do_not_exist() {
    let t = tree();
    for (n, i) in [
        (0, 0),
        (6, 1),
        (2, 5),
        (2, 0),
        (64, 1),
        (usize::MAX, usize::MAX),
    ] {
        assert_eq!(
            t.parameter_index(n, i),
            Err(PolicyError::NodeOutOfRange {
                layer: n,
                node: i,
                height: 5
            })
        );
    }
    for n in 1..=5 {
        let layer = t.layer_range(n);
        assert_eq!(t.parameter_index(n, 1), Ok(layer.start));
        assert_eq!(t.parameter_index(n, 1 << n), Ok(layer.end - 1));
    }
}

/// zeta(2^36, 7) looped 2^36 times (minutes); the closed form answers at once for every j.
#[test]
fn zeta_does_not_loop_over_j() {
    assert_eq!(zeta(1 << 36, 7), 1);
    assert_eq!(zeta(usize::MAX, usize::MAX), 1);
    assert_eq!(zeta(63, usize::MAX), 2);
    assert_eq!(zeta(3, 0), 0);
}

/// The policies' evaluations outside the learner: the unchecked ones read part of a short
/// theta (psi0 of the flat policy with 2 of 4 parameters gave -2.0065); the checked twins
/// refuse it, and a tree whose products overflow.
#[test]
fn the_checked_twins_refuse_what_the_unchecked_evaluations_read_partly() {
    let o = observation();
    let f = FlatCpgPolicy::four();
    assert_eq!(
        f.checked_psi0(&[-5.0, -5.0], &o),
        Err(PolicyError::Length {
            what: "theta",
            expected: 4,
            found: 2
        })
    );
    assert!(matches!(
        f.checked_impulse_probability(&[-5.0; 6], &o),
        Err(PolicyError::Length { found: 6, .. })
    ));
    assert!(matches!(
        f.checked_psi0(&[-5.0, f64::NAN, -5.0, -5.0], &o),
        Err(PolicyError::NonFinite { index: 1, .. })
    ));
    assert!(matches!(
        f.checked_psi0(&[-5.0; 4], &CpgObservation { d: f64::NAN, ..o }),
        Err(PolicyError::InvalidObservation { name: "d", .. })
    ));
    let p = f.checked_impulse_probability(&[-5.0; 4], &o).unwrap();
    assert_eq!(p, f.impulse_probability(&[-5.0; 4], &o));
    let h = HierarchicalCpgPolicy::new();
    for length in [3, 61, 63, 100] {
        assert!(matches!(
            h.checked_psi0(&vec![1.0; length], &o),
            Err(PolicyError::Length { found, .. }) if found == length
        ));
    }
    assert!(matches!(
        h.checked_psi0(&[1e100; 62], &o),
        Err(PolicyError::Overflow { what: "Psi^0", .. })
    ));
    let theta = h.initial_theta([0.5, -0.5]);
    assert_eq!(h.checked_psi0(&theta, &o), Ok(h.psi0(&theta, &o)));
    // The free functions of eq. 29.
    assert!(cpg::checked_impulse_probability(f64::NAN, 0.0).is_err());
    assert!(cpg::checked_impulse_probability(f64::INFINITY, 3.0).is_err());
    assert!(cpg::checked_impulse_probability(1.0, 1e300).is_err());
    assert_eq!(
        cpg::checked_impulse_probability(20.0, 1.5),
        Ok(cpg::impulse_probability(20.0, 1.5))
    );
}

/// The Gaussian bases and the angle reduction gave NaN for a NaN or infinite reading, and an
/// arbitrary angle for nu = 1e300 (its remainder against f64's 2 pi).
#[test]
fn the_bases_refuse_non_finite_and_huge_readings() {
    let mut eight = [0.0; gaussians::EIGHT];
    let mut leaves = [0.0; gaussians::LEAVES];
    assert!(matches!(
        gaussians::eight_basis(f64::NAN, 1.0, &mut eight),
        Err(PolicyError::InvalidObservation { name: "d", .. })
    ));
    assert!(matches!(
        gaussians::leaf_basis(0.3, f64::INFINITY, &mut leaves),
        Err(PolicyError::InvalidObservation { name: "nu", .. })
    ));
    for nu in [f64::INFINITY, f64::NAN, 1e300, -1e10] {
        assert!(gaussians::wrap_angle(nu).is_err(), "{nu}");
    }
    assert_eq!(gaussians::wrap_angle(-1e-18), Ok(0.0));
    gaussians::leaf_basis(1e300, 5.0, &mut leaves).unwrap();
    assert!((leaves.iter().sum::<f64>() - 1.0).abs() < 1e-12);
}

/// A spread of 1e-200 (2 sigma^2 underflows to 0) or means of 1e200 (the squared distance
/// overflows) passed validation, and then every probability was NaN and every draw layer 5.
#[test]
fn release_schedules_whose_exponents_leave_f64_are_refused() {
    let t = tree();
    let means = || vec![10.0, 30.0, 50.0, 70.0, 90.0];
    let refused = |r: Result<LayerRelease, ReleaseError>| {
        matches!(r, Err(ReleaseError::ExponentOutOfRange { .. }))
    };
    assert!(refused(LayerRelease::new(t, 9, means(), 1e-200)));
    assert!(refused(LayerRelease::new(
        t,
        9,
        vec![1e200, 2e200, 3e200, 4e200, 5e200],
        20.0
    )));
    assert!(refused(LayerRelease::new(t, 9, means(), 1e-160)));
    // sigma_H = 1e-140 keeps the early episodes finite (19^2 / 2e-280) but not the last.
    match LayerRelease::new(t, 9, means(), 1e-140) {
        Err(ReleaseError::ExponentOutOfRange { episode, .. }) => assert_eq!(episode, usize::MAX),
        other => panic!("{other:?}"),
    }
    // A tiny but representable spread is a one-hot schedule, a huge one a flat schedule: the
    // limits of eq. 25, and accepted.
    let sharp = LayerRelease::new(t, 9, means(), 1e-100).unwrap();
    assert_eq!(sharp.probabilities(59), vec![0.0, 0.0, 1.0, 0.0, 0.0]);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    assert!((0..20).all(|_| sharp.draw(59, &mut rng) == 3));
    let flat = LayerRelease::new(t, 9, means(), 1e200).unwrap();
    assert_eq!(flat.probabilities(59), vec![0.2; 5]);
    // The paper's schedule is a distribution at every episode, the last included (where
    // l - K0 - mu_n rounds to the same number for every layer, so that it is flat).
    let paper = LayerRelease::paper(9);
    for episode in [0, 59, 1 << 40, usize::MAX] {
        let p = paper.probabilities(episode);
        assert!(
            (p.iter().sum::<f64>() - 1.0).abs() < 1e-12,
            "{episode}: {p:?}"
        );
    }
    assert_eq!(paper.probabilities(1 << 40)[4], 1.0);
}

fn wide() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -10.0f64..10.0,
        1 => (-300i32..=308).prop_map(|e| 10f64.powi(e)),
        1 => (-300i32..=308).prop_map(|e| -(10f64.powi(e))),
        1 => Just(0.0),
    ]
}

/// `wide`, and now and then NaN or an infinity.
fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        12 => wide(),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
    ]
}

/// Lengths around `right`: right, one short, one long, and anything up to a few past it.
fn around(right: usize) -> impl Strategy<Value = usize> {
    prop_oneof![
        4 => Just(right),
        1 => Just(right.saturating_sub(1)),
        1 => Just(right + 1),
        1 => 0..right + 4,
    ]
}

/// An index from the whole range of usize, small ones most often.
fn index() -> impl Strategy<Value = usize> {
    prop_oneof![
        4 => 0usize..70,
        1 => any::<usize>(),
        1 => Just(usize::MAX),
    ]
}

proptest! {
    #![proptest_config(seeded_config(300, 14))]

    /// Any observation is refused or encodes to finite numbers; any finite theta then gives a
    /// log-probability <= 0 (or -inf) or a typed error, for both policy forms.
    #[test]
    fn encodings_and_log_probabilities_are_finite_or_refused(
        lambda in any_f64(), d in any_f64(), nu in any_f64(),
        theta in proptest::collection::vec(wide(), 32),
        action in 0usize..2,
    ) {
        let o = CpgObservation { lambda, d, nu };
        let flat = FlatCpgPolicy::four();
        let h = HierarchicalCpgPolicy::new();
        let accepted = flat.check_observation(&o).is_ok();
        prop_assert_eq!(accepted, h.check_observation(&o).is_ok());
        prop_assert_eq!(
            accepted,
            [lambda, d, nu].iter().all(|v| v.is_finite())
                && lambda.abs() <= cpg::MAX_ANGLE
                && nu.abs() <= cpg::MAX_ANGLE
        );
        if !accepted {
            return Ok(());
        }
        let mut e = vec![0.0; flat.encoding_dim()];
        flat.encode(&o, &mut e);
        prop_assert!(e.iter().all(|v| v.is_finite()), "{e:?}");
        let mut v = vec![0.0; flat.value_dim()];
        flat.value_features(&o, &mut v);
        prop_assert!(v.iter().all(|x| x.is_finite()));
        if let Ok(l) = flat.checked_log_probability(&theta[..4], &e, &action) {
            prop_assert!(!l.is_nan() && l <= 0.0, "{l}");
        }
        let mut e = vec![0.0; h.encoding_dim()];
        h.encode(&o, &mut e);
        prop_assert!(e.iter().all(|v| v.is_finite()));
        let theta = h.initial_theta([theta[0], theta[1]]);
        if let Ok(l) = h.checked_log_probability(&theta, &e, &action) {
            prop_assert!(!l.is_nan() && l <= 0.0, "{l}");
        }
    }

    /// The checked twins with thetas of lengths around the right one and any values: a
    /// finite Psi^0 and a p in [0, 1] that equal the unchecked evaluations to the bit, or a
    /// typed error.
    #[test]
    fn the_checked_twins_are_finite_or_refused(
        (dim, theta) in (0usize..3).prop_flat_map(|form| {
            let dim = [4, 32, 62][form];
            (Just(dim), around(dim).prop_flat_map(|n| proptest::collection::vec(any_f64(), n)))
        }),
        lambda in any_f64(), d in any_f64(), nu in any_f64(),
    ) {
        let o = CpgObservation { lambda, d, nu };
        let (psi0, p, unchecked) = match dim {
            4 | 32 => {
                let f = if dim == 4 { FlatCpgPolicy::four() } else { FlatCpgPolicy::thirty_two() };
                let unchecked = (theta.len() == dim).then(|| f.psi0(&theta, &o));
                (f.checked_psi0(&theta, &o), f.checked_impulse_probability(&theta, &o), unchecked)
            }
            _ => {
                let h = HierarchicalCpgPolicy::new();
                let unchecked = (theta.len() == dim).then(|| h.psi0(&theta, &o));
                let p = h.checked_psi0(&theta, &o).map(|x| cpg::impulse_probability(x, lambda));
                (h.checked_psi0(&theta, &o), p, unchecked)
            }
        };
        prop_assert_eq!(psi0.is_ok(), p.is_ok());
        if let (Ok(psi0), Ok(p)) = (psi0, p) {
            prop_assert!(psi0.is_finite() && (0.0..=1.0).contains(&p), "{psi0} {p}");
            prop_assert_eq!(Some(psi0.to_bits()), unchecked.map(f64::to_bits));
        } else {
            // Beyond the inputs' checks only an overflow refuses: for the tree a product of
            // five parameters, for the flat forms parameters within rounding of f64::MAX.
            let near_max = theta.iter().any(|t| t.abs() > 1e307);
            prop_assert!(
                theta.len() != dim
                    || theta.iter().any(|t| !t.is_finite())
                    || o.validate().is_err()
                    || dim == 62
                    || near_max,
                "refused {theta:?} at {o:?}"
            );
        }
    }

    /// Every evaluation of trees of height 1 to 6 with slices of lengths around the right
    /// ones, any layer and any values: finite results or a typed error, never a panic.
    #[test]
    fn tree_evaluations_are_finite_or_refused(
        (height, theta, leaves, out) in (1usize..=6).prop_flat_map(|h| {
            let t = BinaryTree::new(h).unwrap();
            (
                Just(h),
                around(t.parameter_count()).prop_flat_map(|n| proptest::collection::vec(any_f64(), n)),
                around(t.leaf_count()).prop_flat_map(|n| proptest::collection::vec(wide(), n)),
                around(t.node_count()),
            )
        }),
        layer in prop_oneof![3 => 0usize..8, 1 => Just(usize::MAX)],
    ) {
        let t = BinaryTree::new(height).unwrap();
        let right = theta.len() == t.parameter_count() && leaves.len() == t.leaf_count();
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let mut nodes = vec![0.0; out];
        if t.node_outputs(&theta, &leaves, &mut nodes).is_ok() {
            prop_assert!(right && out == t.node_count() && finite(&nodes));
        }
        let mut ancestors = vec![0.0; out.min(t.parameter_count() + 1)];
        if t.ancestor_products(&theta, &mut ancestors).is_ok() {
            prop_assert!(ancestors.len() == t.parameter_count() && finite(&ancestors));
        }
        let mut basis = vec![0.0; if layer < 8 { 1 << layer } else { 2 }];
        if t.layer_basis(&theta, &leaves, layer, &mut basis).is_ok() {
            prop_assert!(right && (1..=height).contains(&layer) && finite(&basis));
        }
        let mut coefficients = vec![0.0; t.leaf_count()];
        if t.checked_effective_coefficients(&theta, &mut coefficients).is_ok() {
            prop_assert!(theta.len() == t.parameter_count() && finite(&coefficients));
        }
        if let Ok(psi0) = t.output(&theta, &leaves) {
            prop_assert!(right && psi0.is_finite());
        }
    }

    /// parameter_index and zeta over the whole range of usize: an index inside the layer it
    /// names or a typed error, and zeta at once, whatever j.
    #[test]
    fn tree_indices_are_inside_or_refused(
        height in 1usize..=16,
        n in index(),
        i in index(),
        j in index(),
    ) {
        let t = BinaryTree::new(height).unwrap();
        match t.parameter_index(n, i) {
            Ok(k) => {
                prop_assert!(t.layer_range(n).contains(&k), "{n}, {i}: {k}");
                prop_assert_eq!(t.layer_of(&t.layer_range(n)), Some(n));
            }
            Err(PolicyError::NodeOutOfRange { .. }) => {
                prop_assert!(n == 0 || n > height || i == 0 || i > (1 << n));
            }
            Err(e) => prop_assert!(false, "{e}"),
        }
        let z = zeta(j, i);
        prop_assert!(z <= i && (i == 0 || z >= 1));
        if j < 70 {
            prop_assert_eq!(z, (0..j).fold(i, |index, _| index.div_ceil(2)));
        }
    }

    /// Any release schedule is refused or gives, at any episode, finite probabilities that sum
    /// to one and draws inside the tree, as a block of whole layers.
    #[test]
    fn release_schedules_are_distributions_or_refused(
        (height, means) in (1usize..=6).prop_flat_map(|h| {
            (Just(h), around(h).prop_flat_map(|n| proptest::collection::vec(any_f64(), n)))
        }),
        spread in any_f64(),
        initial_trajectories in index(),
        episode in index(),
        seed in any::<u64>(),
    ) {
        let t = BinaryTree::new(height).unwrap();
        let Ok(mut schedule) = LayerRelease::new(t, initial_trajectories, means, spread) else {
            return Ok(());
        };
        let p = schedule.probabilities(episode);
        prop_assert!(p.iter().all(|x| x.is_finite() && *x >= 0.0), "{p:?}");
        prop_assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{p:?}");
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let layer = schedule.draw(episode, &mut rng);
        prop_assert!((1..=height).contains(&layer));
        let block = schedule.block(episode, 0, t.parameter_count(), &mut rng);
        prop_assert!(t.layer_of(&block).is_some(), "{block:?}");
    }

    /// The bases and the free functions of eq. 29 on any reading: a distribution, an angle in
    /// [0, 2 pi) and a probability in [0, 1], or a typed error.
    #[test]
    fn bases_and_probabilities_are_finite_or_refused(
        d in any_f64(), nu in any_f64(), psi0 in any_f64(), lambda in any_f64(),
    ) {
        let mut eight = [0.0; gaussians::EIGHT];
        let mut leaves = [0.0; gaussians::LEAVES];
        let distribution = |v: &[f64]| {
            v.iter().all(|x| x.is_finite() && *x >= 0.0) && (v.iter().sum::<f64>() - 1.0).abs() < 1e-12
        };
        if gaussians::eight_basis(d, nu, &mut eight).is_ok() {
            prop_assert!(distribution(&eight), "{eight:?}");
        }
        if gaussians::leaf_basis(d, nu, &mut leaves).is_ok() {
            prop_assert!(distribution(&leaves), "{leaves:?}");
        }
        if let Ok(w) = gaussians::wrap_angle(nu) {
            prop_assert!((0.0..std::f64::consts::TAU).contains(&w), "{w}");
        }
        if let Ok(p) = cpg::checked_impulse_probability(psi0, lambda) {
            prop_assert!((0.0..=1.0).contains(&p), "{p}");
            prop_assert_eq!(p.to_bits(), cpg::impulse_probability(psi0, lambda).to_bits());
        }
    }
}
