//! Every bad input returns its typed error, never a panic or a silent NaN.

use lstdq::{
    AdvantageTrajectory, EpisodeEnd, LstdError, LstdParams, QTrajectory, RecursiveInverse,
    RecursiveLstdq, SolveOptions, Statistics, StatisticsBuilder,
};

fn params() -> LstdParams {
    LstdParams::new(0.9, 0.5, 1e-3).unwrap()
}

#[test]
fn parameters_out_of_range() {
    for (g, l, d, name) in [
        (-0.1, 0.5, 0.0, "gamma"),
        (1.1, 0.5, 0.0, "gamma"),
        (f64::NAN, 0.5, 0.0, "gamma"),
        (0.9, -0.5, 0.0, "lambda"),
        (0.9, 1.5, 0.0, "lambda"),
        (0.9, f64::NAN, 0.0, "lambda"),
        (0.9, 0.5, -1.0, "delta"),
        (0.9, 0.5, f64::INFINITY, "delta"),
        (0.9, 0.5, f64::NAN, "delta"),
    ] {
        match LstdParams::new(g, l, d) {
            Err(LstdError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("({g}, {l}, {d}): {other:?}"),
        }
    }
    assert!(matches!(
        SolveOptions::new(-1.0),
        Err(LstdError::InvalidParameter { .. })
    ));
    assert!(matches!(
        SolveOptions::new(0.0).unwrap().with_max_condition(0.5),
        Err(LstdError::InvalidParameter { .. })
    ));
    assert!(matches!(
        RecursiveInverse::new(2, 0.0),
        Err(LstdError::InvalidParameter { .. })
    ));
    assert!(matches!(
        RecursiveInverse::new(0, 1.0),
        Err(LstdError::ZeroDimension)
    ));
}

#[test]
fn bad_trajectories_name_trajectory_and_step() {
    let mut b = StatisticsBuilder::new(2, params()).unwrap();
    let good_f = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
    let good_r = [0.0, 1.0];
    // One good trajectory first, so the index in the errors is 1.
    b.add(&QTrajectory::new(
        2,
        &good_f,
        &good_r,
        EpisodeEnd::Truncated,
    ))
    .unwrap();

    let err = b
        .add(&QTrajectory::new(2, &good_f, &[], EpisodeEnd::Truncated))
        .unwrap_err();
    assert_eq!(err, LstdError::EmptyTrajectory { trajectory: 1 });

    let err = b
        .add(&QTrajectory::new(
            2,
            &good_f[..4],
            &good_r,
            EpisodeEnd::Truncated,
        ))
        .unwrap_err();
    assert!(matches!(
        err,
        LstdError::DimensionMismatch {
            trajectory: 1,
            what: "features",
            expected: 6,
            found: 4
        }
    ));

    let err = b
        .add(&QTrajectory::new(
            3,
            &good_f,
            &good_r,
            EpisodeEnd::Truncated,
        ))
        .unwrap_err();
    assert!(matches!(
        err,
        LstdError::DimensionMismatch {
            trajectory: 1,
            what: "feature dimension",
            ..
        }
    ));

    let nan_f = [1.0, 0.0, 0.0, f64::NAN, 1.0, 1.0];
    let err = b
        .add(&QTrajectory::new(2, &nan_f, &good_r, EpisodeEnd::Truncated))
        .unwrap_err();
    assert!(matches!(
        err,
        LstdError::NonFinite {
            trajectory: 1,
            step: 1,
            what: "feature",
            ..
        }
    ));

    let err = b
        .add(&QTrajectory::new(
            2,
            &good_f,
            &[0.0, f64::INFINITY],
            EpisodeEnd::Truncated,
        ))
        .unwrap_err();
    assert!(matches!(
        err,
        LstdError::NonFinite {
            trajectory: 1,
            step: 1,
            what: "reward",
            ..
        }
    ));

    for bad in [-0.5, f64::NAN, f64::INFINITY] {
        let rho = [1.0, 1.0, bad];
        let err = b
            .add(&QTrajectory::new(2, &good_f, &good_r, EpisodeEnd::Truncated).with_rho(&rho))
            .unwrap_err();
        assert!(
            matches!(
                err,
                LstdError::InvalidRho {
                    trajectory: 1,
                    step: 2,
                    ..
                }
            ),
            "{err:?}"
        );
        let g = [1.0, bad];
        let err = b
            .add(
                &QTrajectory::new(2, &good_f, &good_r, EpisodeEnd::Truncated)
                    .with_start_weights(&g),
            )
            .unwrap_err();
        assert!(
            matches!(
                err,
                LstdError::InvalidStartWeight {
                    trajectory: 1,
                    step: 1,
                    ..
                }
            ),
            "{err:?}"
        );
    }
    let err = b
        .add(&QTrajectory::new(2, &good_f, &good_r, EpisodeEnd::Truncated).with_rho(&[1.0, 1.0]))
        .unwrap_err();
    assert!(matches!(
        err,
        LstdError::DimensionMismatch { what: "rho", .. }
    ));
    // A terminal episode may omit rho_T.
    b.add(&QTrajectory::new(2, &good_f, &good_r, EpisodeEnd::Terminal).with_rho(&[1.0, 1.0]))
        .unwrap();

    // Nothing of the refused trajectories was kept: two good ones are in.
    assert_eq!(b.finish().trajectories(), 2);
}

#[test]
fn bad_advantage_trajectories() {
    let mut b = StatisticsBuilder::new(3, params()).unwrap();
    let psi = [1.0, 1.0, 1.0];
    let adv = [0.5, -0.5, 0.1, 0.2];
    let r = [0.0, -1.0];
    b.add_advantage(&AdvantageTrajectory::new(
        1,
        &psi,
        2,
        &adv,
        &r,
        EpisodeEnd::Truncated,
    ))
    .unwrap();
    let err = b
        .add_advantage(&AdvantageTrajectory::new(
            1,
            &psi,
            2,
            &adv[..3],
            &r,
            EpisodeEnd::Truncated,
        ))
        .unwrap_err();
    assert!(matches!(
        err,
        LstdError::DimensionMismatch {
            trajectory: 1,
            what: "advantage features",
            ..
        }
    ));
    let err = b
        .add_advantage(&AdvantageTrajectory::new(
            1,
            &psi,
            1,
            &adv[..2],
            &r,
            EpisodeEnd::Truncated,
        ))
        .unwrap_err();
    assert!(matches!(
        err,
        LstdError::DimensionMismatch {
            what: "feature dimension p + m",
            ..
        }
    ));
    let bad_adv = [0.5, -0.5, f64::NAN, 0.2];
    let err = b
        .add_advantage(&AdvantageTrajectory::new(
            1,
            &psi,
            2,
            &bad_adv,
            &r,
            EpisodeEnd::Truncated,
        ))
        .unwrap_err();
    assert!(matches!(
        err,
        LstdError::NonFinite {
            step: 1,
            what: "advantage feature",
            ..
        }
    ));
    let err = b
        .add_advantage(
            &AdvantageTrajectory::new(1, &psi, 2, &adv, &r, EpisodeEnd::Truncated).with_rho(&[1.0]),
        )
        .unwrap_err();
    assert!(matches!(
        err,
        LstdError::DimensionMismatch { what: "rho", .. }
    ));
}

#[test]
fn overflowing_importance_weights_are_refused() {
    let t = 400;
    let f = vec![1.0; t + 1];
    let r = vec![1.0; t];
    let rho = vec![1e3; t + 1];
    let mut b = StatisticsBuilder::new(1, LstdParams::new(1.0, 1.0, 0.0).unwrap()).unwrap();
    let err = b
        .add(&QTrajectory::new(1, &f, &r, EpisodeEnd::Truncated).with_rho(&rho))
        .unwrap_err();
    assert!(
        matches!(err, LstdError::TraceOverflow { trajectory: 0, .. }),
        "{err:?}"
    );
    assert_eq!(b.finish().trajectories(), 0);
}

#[test]
fn singular_and_ill_conditioned_systems() {
    // All-zero features give A = 0: singular without a regulariser.
    let f = [0.0; 6];
    let r = [1.0, 1.0];
    let mut b = StatisticsBuilder::new(2, LstdParams::new(0.9, 0.5, 0.0).unwrap()).unwrap();
    b.add(&QTrajectory::new(2, &f, &r, EpisodeEnd::Truncated))
        .unwrap();
    let stats = b.finish();
    match stats.solve(0.0) {
        Err(LstdError::Singular { condition }) => assert!(condition.is_infinite()),
        other => panic!("{other:?}"),
    }
    // With delta > 0 the same statistics solve to w = 0.
    assert_eq!(stats.solve(1.0).unwrap().w, vec![0.0, 0.0]);

    // A nearly singular A: condition about 2e14, above the default limit 1e12.
    let a = lstdq::MatRef::from_column_major_slice(&[1.0, 1.0, 1.0, 1.0 + 1e-14], 2, 2);
    let stats = Statistics::from_parts(a, &[1.0, 1.0]).unwrap();
    match stats.solve(0.0) {
        Err(LstdError::IllConditioned { condition, limit }) => {
            assert!(condition > 1e13 && condition < 1e16, "{condition:e}");
            assert_eq!(limit, 1e12);
        }
        other => panic!("{other:?}"),
    }
    // Raising the limit accepts it.
    let opts = SolveOptions::new(0.0)
        .unwrap()
        .with_max_condition(f64::INFINITY)
        .unwrap();
    assert!(stats.solve_with(&opts).is_ok());
}

#[test]
fn non_finite_statistics_and_bad_merges() {
    let a = lstdq::MatRef::from_column_major_slice(&[f64::NAN], 1, 1);
    let stats = Statistics::from_parts(a, &[1.0]).unwrap();
    assert_eq!(
        stats.solve(0.0).unwrap_err(),
        LstdError::NonFiniteStatistics
    );
    let mut two = Statistics::zeros(2).unwrap();
    assert!(matches!(
        two.merge(&Statistics::zeros(3).unwrap()),
        Err(LstdError::MergeMismatch {
            expected: 2,
            found: 3
        })
    ));
    assert!(two.scale(-1.0).is_err());
    assert!(two.scale(f64::NAN).is_err());
    let bad = lstdq::MatRef::from_column_major_slice(&[1.0, 2.0], 2, 1);
    assert!(Statistics::from_parts(bad, &[1.0, 1.0]).is_err());
}

#[test]
fn bad_recursive_updates() {
    let mut inv = RecursiveInverse::new(2, 1.0).unwrap();
    assert!(matches!(
        inv.rank_one_update(&[1.0], &[1.0, 0.0]),
        Err(LstdError::VectorLength { what: "x", .. })
    ));
    assert!(matches!(
        inv.rank_one_update(&[1.0, f64::NAN], &[1.0, 0.0]),
        Err(LstdError::NonFinite { .. })
    ));
    // B = I + x y' with y' x = -1 is singular: the update is refused and B^-1 kept.
    let before = inv.inverse().to_vec();
    let err = inv.rank_one_update(&[1.0, 0.0], &[-1.0, 0.0]).unwrap_err();
    assert!(
        matches!(err, LstdError::SingularUpdate { update: 0, .. }),
        "{err:?}"
    );
    assert_eq!(inv.inverse(), &before[..]);
    assert!(RecursiveLstdq::new(2, LstdParams::new(0.9, 0.5, 0.0).unwrap()).is_err());
}

#[test]
fn zero_dimension_builder() {
    // Refused at construction, before any trajectory can be added.
    assert_eq!(
        StatisticsBuilder::new(0, params()).unwrap_err(),
        LstdError::ZeroDimension
    );
    assert_eq!(
        Statistics::zeros(0).unwrap().solve(1.0).unwrap_err(),
        LstdError::ZeroDimension
    );
}
