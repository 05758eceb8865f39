//! Scenario (b), the Herbst manoeuvre (MODEL.md §8.2, §8.3): the paper's conclusions checked on
//! the surrogate airframe (not the paper's aircraft).

use crate::common;
use common::*;
use flightbench::model::Airframe;
use flightbench::sim::closed_loop::Frame;

const NOZZLES: [usize; 4] = [3, 4, 5, 6];

/// Times at which any nozzle sits at its magnitude or rate limit (MODEL.md §9 tests).
fn nozzle_saturated(f: &Frame, af: &Airframe) -> bool {
    NOZZLES.iter().any(|&i| {
        f.plant_state.delta[i].abs() >= 0.98 * af.act_mag_limit[i]
            || f.plant.dx.delta[i].abs() >= 0.98 * af.act_rate_limit[i]
    })
}

#[test]
fn herbst_case1_flies_the_manoeuvre_and_reverses_heading() {
    let (r, frames) = run_with_frames("herbst-case1", &[]);
    assert!(r.is_ok(), "{}", r.status);
    let m = &r.metrics;
    assert!(m.max_alpha_deg >= 65.0, "max alpha {}", m.max_alpha_deg);
    assert!(
        (150.0..=210.0).contains(&m.track_change_deg.abs()),
        "track change {}",
        m.track_change_deg
    );
    assert!(
        m.manifold_time_s.is_some(),
        "case 1 must reach the manifold"
    );
    // Surfaces are commanded exactly zero above 55° (weighted pseudo-inverse, w_s = 0).
    let mut above = 0;
    for f in &frames {
        if f.plant_state.alpha > 55f64.to_radians() {
            above += 1;
            assert_eq!(f.control.w_s, 0.0);
            for i in 0..3 {
                assert_eq!(
                    f.control.u_d[i], 0.0,
                    "surface {i} commanded at t = {}",
                    f.t_s
                );
            }
        }
    }
    assert!(above > 1000, "only {above} samples above 55°");
}

#[test]
fn herbst_compensation_cases_order_as_in_the_paper() {
    let r1 = run_metrics("herbst-case1", &[]);
    let r2 = run_metrics("herbst-case2", &[]);
    let r3 = run_metrics("herbst-case3", &[]);
    for r in [&r1, &r2, &r3] {
        assert!(r.is_ok(), "{}: {}", r.scenario, r.status);
    }
    let (a, b, c) = (
        r1.metrics.rmse_deg,
        r2.metrics.rmse_deg,
        r3.metrics.rmse_deg,
    );
    assert!(a < b && b < c, "rmse case1 {a}, case2 {b}, case3 {c}");
}

#[test]
fn herbst_nozzles_saturate_while_compensated_errors_stay_bounded() {
    let af = Airframe::builtin();
    let (r, frames) = run_with_frames("herbst-case1", &[]);
    assert!(r.is_ok());
    let sat: Vec<&Frame> = frames.iter().filter(|f| nozzle_saturated(f, &af)).collect();
    assert!(!sat.is_empty(), "no nozzle reached a limit");
    let sat_end = sat.last().map(|f| f.t_s).unwrap_or(0.0);
    let deg = f64::to_degrees;
    for f in &frames {
        if f.t_s < 1.0 {
            continue; // the initial adaptation transient from the wrong model
        }
        assert!(deg(f.control.eps1.amax()) < 0.5, "eps1 at t = {}", f.t_s);
        assert!(deg(f.control.eps2.amax()) < 1.0, "eps2 at t = {}", f.t_s);
    }
    // After the episode the compensated errors return well inside the bounds.
    let after = frames.iter().filter(|f| f.t_s > sat_end + 0.5);
    let worst = after.fold(0.0f64, |w, f| w.max(deg(f.control.eps2.amax())));
    assert!(worst < 0.1, "eps2 after saturation {worst} deg/s");
}

#[test]
fn herbst_saturation_case_holds_yaw_nozzles_at_their_magnitude_limit() {
    let af = Airframe::builtin();
    let (r, frames) = run_with_frames("herbst-saturation", &[]);
    assert!(r.is_ok(), "{}", r.status);
    let a = &r.metrics.actuators;
    assert!(
        a.dyl.mag_sat_fraction > 0.0 && a.dyr.mag_sat_fraction > 0.0,
        "{a:?}"
    );
    // MODEL.md §8.3: ≈ 0.13 s at the magnitude limit inside a ≈ 0.48 s episode.
    let at_limit_s = a.dyl.mag_sat_fraction * r.metrics.samples as f64 * 0.005;
    assert!(
        (0.05..0.3).contains(&at_limit_s),
        "{at_limit_s} s at the limit"
    );
    assert!(
        (0.3..0.7).contains(&a.dyl.longest_sat_s),
        "episode {} s",
        a.dyl.longest_sat_s
    );
    // Method-independent saturation error: the tracking error is large while eps stays small.
    assert!(
        r.metrics.max_error_deg > 5.0,
        "max error {}",
        r.metrics.max_error_deg
    );
    let sat_end = frames
        .iter()
        .filter(|f| nozzle_saturated(f, &af))
        .map(|f| f.t_s)
        .fold(0.0, f64::max);
    assert!(
        sat_end > 6.5 && sat_end < 9.0,
        "saturation ends at {sat_end}"
    );
    for f in frames.iter().filter(|f| f.t_s > 1.0) {
        assert!(
            f.control.eps1.amax().to_degrees() < 0.5,
            "eps1 at t = {}",
            f.t_s
        );
        assert!(
            f.control.eps2.amax().to_degrees() < 1.0,
            "eps2 at t = {}",
            f.t_s
        );
    }
    let after = frames.iter().filter(|f| f.t_s > sat_end + 1.0);
    let worst = after.fold(0.0f64, |w, f| w.max(f.control.eps2.amax().to_degrees()));
    assert!(worst < 0.1, "eps2 after saturation {worst} deg/s");
    assert!(r.metrics.track_change_deg.abs() > 150.0);
}

/// MODEL.md §11: a wrong sign of g34 = g35 makes the lateral loop depart. The plant-vs-model
/// consistency tests catch it; here the closed loop shows why it matters: the correct sign flies
/// the manoeuvre with |beta| below 1°.
#[test]
fn herbst_sideslip_stays_small() {
    let (_, frames) = run_with_frames("herbst-case1", &[]);
    let worst = frames
        .iter()
        .fold(0.0f64, |w, f| w.max(f.plant_state.beta.abs()));
    assert!(
        worst.to_degrees() < 1.0,
        "max |beta| {} deg",
        worst.to_degrees()
    );
}
