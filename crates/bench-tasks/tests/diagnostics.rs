//! The mechanism study's diagnostics change nothing in the learning: a diagnosed run of the
//! tree learns, passes and tests exactly as the plain run of the same seed.

use bench_tasks::experiments::{
    ExperimentError, Method, MethodSettings, Profile, run, run_diagnosed,
};

#[test]
fn a_diagnosed_run_is_the_plain_run_with_diagnostics_beside_it() {
    // Twelve episodes of Table 4's tree: learning starts at K0 = 9, so the last three have
    // iterations (and a store of ten to split).
    let settings = MethodSettings::with_profile(Method::Hierarchical, Profile::Tuned);
    let plain = run(&settings, 41, 12, &mut |_| {}).unwrap();
    let (diagnosed, diagnostics) = run_diagnosed(&settings, 41, 12).unwrap();
    assert_eq!(diagnosed.first_pass, plain.first_pass);
    assert_eq!(diagnosed.evaluation, plain.evaluation);
    assert_eq!(diagnosed.success, plain.success);
    for (a, b) in diagnosed.episodes.iter().zip(&plain.episodes) {
        assert_eq!(
            (a.steps, &a.theta),
            (b.steps, &b.theta),
            "episode {}",
            a.episode
        );
    }
    assert_eq!(diagnostics.len(), 12);
    for d in &diagnostics {
        let learning = d.episode >= 9;
        // Before K0 nothing is updated: no split, no change of the policy.
        assert_eq!(d.split_half_cosine.is_some(), learning, "{d:?}");
        if learning {
            let c = d.split_half_cosine.unwrap();
            assert!((-1.0..=1.0).contains(&c), "{d:?}");
            assert!(d.mean_kl >= 0.0 && d.mean_kl.is_finite(), "{d:?}");
        } else {
            assert_eq!((d.mean_kl, d.changed_actions), (0.0, 0.0), "{d:?}");
        }
        assert!((0.0..=1.0).contains(&d.changed_actions));
        assert!(d.max_abs_theta.is_finite());
    }
    // On-NAC keeps one trajectory: nothing to split.
    let on = MethodSettings::with_profile(Method::OnNac, Profile::Tuned);
    assert!(matches!(
        run_diagnosed(&on, 1, 1),
        Err(ExperimentError::DiagnosticNeedsOffNac)
    ));
}
