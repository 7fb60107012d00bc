//! The library edges (issue 14): the CPG policies refuse what they cannot evaluate (a theta
//! of the wrong length, an action outside {0, 1}, a non-finite observation) instead of
//! returning a number. `docs/reliability.md` lists what was tried.

use hier_policy::{CpgObservation, FlatCpgPolicy, HierarchicalCpgPolicy};
use nac::{NacError, Policy};
use off_nac_tests::seeded_config;
use proptest::prelude::*;

fn encoding<P: Policy<Observation = CpgObservation>>(p: &P) -> Vec<f64> {
    let mut e = vec![0.0; p.encoding_dim()];
    p.encode(
        &CpgObservation {
            lambda: 1.5,
            d: 0.3,
            nu: 1.0,
        },
        &mut e,
    );
    e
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

#[test]
fn non_finite_observations_are_refused() {
    let p = FlatCpgPolicy::thirty_two();
    for o in [
        CpgObservation {
            lambda: f64::NAN,
            d: 0.1,
            nu: 0.0,
        },
        CpgObservation {
            lambda: 0.0,
            d: f64::INFINITY,
            nu: 0.0,
        },
        CpgObservation {
            lambda: 0.0,
            d: 0.1,
            nu: f64::NEG_INFINITY,
        },
    ] {
        assert!(p.check_observation(&o).is_err(), "{o:?}");
        assert!(HierarchicalCpgPolicy::new().check_observation(&o).is_err());
    }
}

fn wide() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -10.0f64..10.0,
        1 => (-300i32..=308).prop_map(|e| 10f64.powi(e)),
        1 => (-300i32..=308).prop_map(|e| -(10f64.powi(e))),
        1 => Just(0.0),
    ]
}

proptest! {
    #![proptest_config(seeded_config(300, 14))]

    /// Any finite observation encodes to finite numbers; any finite theta then gives a
    /// log-probability <= 0 (or -inf) or a typed error, for both policy forms.
    #[test]
    fn encodings_and_log_probabilities_are_finite_or_refused(
        lambda in wide(), d in wide(), nu in wide(),
        theta in proptest::collection::vec(wide(), 32),
        action in 0usize..2,
    ) {
        let o = CpgObservation { lambda, d, nu };
        let flat = FlatCpgPolicy::four();
        let h = HierarchicalCpgPolicy::new();
        prop_assert!(flat.check_observation(&o).is_ok());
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
}
