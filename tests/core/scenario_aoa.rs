//! Scenario (a), angle-of-attack tracking (MODEL.md §8.1): NCEA against the three CEA cases, and
//! the estimator contracts of §5.7 (I&I convergence to the manifold, rank-deficient D1, Remark 4).

use crate::common;
use common::*;
use flightbench::metrics::{RATE_RESIDUAL_THRESHOLD_RAD_S2, SIGMA_RESIDUAL_THRESHOLD_RAD_S};
use nalgebra::Vector3;

#[test]
fn ncea_tracks_better_than_every_cea_case_and_cea_cases_differ() {
    let ncea = run_metrics("aoa-ncea", &[]);
    assert!(ncea.is_ok(), "{}", ncea.status);
    let mut cea = Vec::new();
    for name in ["aoa-cea1", "aoa-cea2", "aoa-cea3"] {
        let r = run_metrics(name, &[]);
        assert!(r.is_ok(), "{name}: {}", r.status);
        assert!(
            ncea.metrics.rmse_deg < r.metrics.rmse_deg,
            "NCEA {} vs {name} {}",
            ncea.metrics.rmse_deg,
            r.metrics.rmse_deg
        );
        cea.push(r.metrics.rmse_deg);
    }
    // The three gain cases are genuinely different controllers (slow < medium < fast adaptation).
    assert!(cea[0] > cea[1] && cea[1] > cea[2], "CEA rmse {cea:?}");
    assert!((cea[0] - cea[2]) / cea[2] > 0.2, "CEA rmse {cea:?}");
    // No actuator limit is reached in scenario (a) (MODEL.md §8.1).
    for (name, a) in ncea.metrics.actuators.entries() {
        assert_eq!(a.sat_episodes, 0, "{name}");
    }
}

#[test]
fn ncea_estimates_reach_the_manifold_and_theta2_converges_but_theta1_need_not() {
    let (r, frames) = run_with_frames("aoa-ncea", &[]);
    assert!(r.is_ok());
    let last = frames.last().unwrap();
    let theta1 = Vector3::new(0.0, 0.0, -0.20);
    let theta2 = Vector3::new(0.0, 0.06, 0.0);
    // ||D2 theta2_tilde|| below threshold and theta2_hat within 5 % of the true theta2.
    assert!(
        last.manifold.r_d2 < RATE_RESIDUAL_THRESHOLD_RAD_S2,
        "r_D2 {}",
        last.manifold.r_d2
    );
    let e2 = (last.control.theta2_hat - theta2).norm() / theta2.norm();
    assert!(
        e2 < 0.05,
        "theta2_hat {:?} off by {e2}",
        last.control.theta2_hat
    );
    // ||D1 theta1_tilde|| below threshold, while theta1_hat is NOT theta1: rank D1 = 2 < 3, the
    // estimator converges onto the manifold, not onto the parameter.
    assert!(
        last.manifold.r_d1 < SIGMA_RESIDUAL_THRESHOLD_RAD_S,
        "r_D1 {}",
        last.manifold.r_d1
    );
    let e1 = (last.control.theta1_hat - theta1).norm();
    assert!(
        e1 > 0.01,
        "theta1_hat {:?} equals theta1",
        last.control.theta1_hat
    );
    assert!(r.metrics.manifold_time_s.is_some());
    // theta1_hat moves only when alpha changes (MODEL.md V8): frozen over the final 5 s hold.
    let at25 = frames
        .iter()
        .find(|f| f.t_s >= 25.0)
        .unwrap()
        .control
        .theta1_hat;
    let change = (last.control.theta1_hat - at25).norm() / at25.norm();
    assert!(
        change < 0.01,
        "theta1_hat changed {change} over the final hold"
    );
    // …and it did move when alpha changed the null space of D1 (hold at 7.5° vs hold at 20°).
    let at3 = frames
        .iter()
        .find(|f| f.t_s >= 3.0)
        .unwrap()
        .control
        .theta1_hat;
    let at9 = frames
        .iter()
        .find(|f| f.t_s >= 9.5)
        .unwrap()
        .control
        .theta1_hat;
    assert!((at9 - at3).norm() > 0.01 * at3.norm(), "{at3:?} -> {at9:?}");
}

/// Remark 4 (I&I invariance): with eta known (alpha below the 15° onset, so eta ≡ 0) and the
/// estimates started at the truth, theta_hat stays there: the manifold is invariant.
#[test]
fn remark_4_estimates_started_on_the_manifold_stay_frozen() {
    let overrides = [
        "commands.alpha_deg={ kind = \"knots\", knots = [[0, 7.5], [3, 7.5], [6, 12], [10, 12], [13, 5], [16, 5], [19, 7.5]] }",
        "controller.theta1_hat0=[0.0, 0.0, -0.20]",
        "controller.theta2_hat0=[0.0, 0.06, 0.0]",
    ];
    let (r, frames) = run_with_frames("aoa-ncea", &overrides);
    assert!(r.is_ok(), "{}", r.status);
    let mut worst1 = 0.0f64;
    let mut worst2 = 0.0f64;
    for f in &frames {
        assert!(
            f.plant_state.eta.iter().all(|e| *e == 0.0),
            "eta must stay zero below 15°"
        );
        worst1 = worst1.max((f.control.theta1_hat - Vector3::new(0.0, 0.0, -0.20)).amax());
        worst2 = worst2.max((f.control.theta2_hat - Vector3::new(0.0, 0.06, 0.0)).amax());
    }
    // Only the unmodelled nozzle remainder R_TV (MODEL.md §2.6, cubic in the pitch-nozzle
    // deflection) disturbs the invariance: ~1e-6 against an adaptation of 0.06 from zero.
    assert!(worst1 < 1e-5, "theta1_hat left the truth by {worst1:e}");
    assert!(worst2 < 1e-5, "theta2_hat left the truth by {worst2:e}");
    // Contrast: started at zero, the same run adapts (the test is not vacuous).
    let (_, moving) = run_with_frames("aoa-ncea", &overrides[..1]);
    let end = moving.last().unwrap().control.theta2_hat;
    assert!((end[1] - 0.06).abs() < 0.003 && moving[0].control.theta2_hat == Vector3::zeros());
}

/// The I&I observer alone (theta known exactly: no uncertainty, no parameter compensation):
/// eta_hat → eta during the Herbst pitch-up, and ||W eta_tilde|| decreases once the unsteady
/// forcing settles.
#[test]
fn observer_alone_estimates_the_unsteady_states() {
    let overrides = [
        "uncertainty={ d_cx = 0.0, d_cy = 0.0, d_cz = 0.0, d_cl = 0.0, d_cm = 0.0, d_cn = 0.0 }",
        "controller.compensate_parameters=false",
    ];
    let (r, frames) = run_with_frames("herbst-case1", &overrides);
    assert!(r.is_ok(), "{}", r.status);
    let norm = |f: &flightbench::sim::closed_loop::Frame| {
        let eta = nalgebra::SVector::<f64, 5>::from_column_slice(&f.plant_state.eta);
        let m = &f.control.model;
        ((m.w1 * eta).norm_squared() + (m.w2 * eta).norm_squared()).sqrt()
    };
    // During the pitch-up (t in [2, 3] s) the unsteady effect is large and well estimated.
    let pitch_up: Vec<_> = frames
        .iter()
        .filter(|f| f.t_s >= 2.0 && f.t_s <= 3.0)
        .collect();
    let effect = pitch_up.iter().map(|f| norm(f)).fold(0.0, f64::max);
    let error = pitch_up.iter().map(|f| f.manifold.r_w).fold(0.0, f64::max);
    assert!(effect > 1e-2, "unsteady effect too small to test: {effect}");
    assert!(
        error < 1e-2 * effect,
        "||W eta_tilde|| {error} vs ||W eta|| {effect}"
    );
    // Decreasing: in the hold at 70° after the roll (t in [10.5, 13.25] s) the residual decays.
    let window = |a: f64, b: f64| {
        frames
            .iter()
            .filter(|f| f.t_s >= a && f.t_s <= b)
            .map(|f| f.manifold.r_w)
            .fold(0.0, f64::max)
    };
    let (early, late) = (window(10.5, 11.0), window(12.75, 13.25));
    assert!(late < 0.1 * early, "r_W {early:e} -> {late:e}");
    let mut prev = f64::INFINITY;
    for k in 0..11 {
        let w = window(10.5 + 0.25 * k as f64, 10.75 + 0.25 * k as f64);
        assert!(
            w <= prev * 1.05,
            "r_W rose in the hold at window {k}: {w:e} > {prev:e}"
        );
        prev = w;
    }
    // eta_hat → eta componentwise during the pitch-up.
    for f in &pitch_up {
        for i in 0..5 {
            let (est, tru) = (f.control.eta_hat[i], f.plant_state.eta[i]);
            assert!(
                (est - tru).abs() < 1e-3 + 0.02 * tru.abs(),
                "eta[{i}] {est} vs {tru} at t = {}",
                f.t_s
            );
        }
    }
}

/// The documented sensitivity variants (MODEL.md §8.1, V1, V9) run and reproduce MODEL.md's
/// findings: with the paper's scalar gamma2 = 2e-3 the pitch channel adapts too slowly — the D2
/// residual never converges and NCEA loses to the CEA cases; with the unscaled scalar CEA gains
/// the slow and medium cases do not reach the D2 manifold in 30 s, while the scaled ones do.
#[test]
fn sensitivity_variants_run_and_behave_as_documented() {
    let scalar = run_metrics("aoa-ncea", &["controller.gamma2=[2e-3, 2e-3, 2e-3]"]);
    assert!(scalar.is_ok(), "{}", scalar.status);
    for name in ["aoa-cea1", "aoa-cea2", "aoa-cea3"] {
        let cea = run_metrics(name, &[]);
        assert!(
            scalar.metrics.rmse_deg > cea.metrics.rmse_deg,
            "{} vs {name} {}",
            scalar.metrics.rmse_deg,
            cea.metrics.rmse_deg
        );
    }
    assert!(
        scalar.metrics.manifold_time_d2_s.is_none(),
        "D2 residual should not converge"
    );
    for (name, unscaled) in [("aoa-cea1", 0.003), ("aoa-cea2", 0.01)] {
        let scaled = run_metrics(name, &[]);
        let g = format!("controller.gamma4=[{unscaled}, {unscaled}, {unscaled}]");
        let r = run_metrics(name, &[&g]);
        assert!(r.is_ok(), "{}", r.status);
        assert!(scaled.metrics.manifold_time_d2_s.is_some(), "{name} scaled");
        assert!(
            r.metrics.manifold_time_d2_s.is_none(),
            "{name} unscaled reached the D2 manifold"
        );
    }
}
