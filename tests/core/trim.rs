//! Trim (MODEL.md §6) against the check values of §6 and §8.

use crate::common;
use common::*;
use flightbench::model::{trim, Airframe, Plant, TrimError, TrimRequest};
use flightbench::sim::{simulate, steps_for, OpenLoop};

#[test]
fn nominal_trim_matches_model_md_check_values() {
    let plant = Plant::new(Airframe::builtin());
    let t = trim(&plant, &TrimRequest::default()).unwrap();
    assert_close("Vt", t.vt_m_s, 139.2398, 1e-4);
    assert_close("T", t.thrust_n, 7258.56, 1e-2);
    assert_close("de", t.delta_rad[1].to_degrees(), -3.7400, 1e-4);
    assert_close("dzl", t.delta_rad[5].to_degrees(), -0.3597, 1e-4);
    assert_close("dzr", t.delta_rad[6].to_degrees(), -0.3597, 1e-4);
    for i in [0, 2, 3, 4] {
        assert_eq!(
            t.delta_rad[i], 0.0,
            "lateral deflection {i} must be exactly zero"
        );
    }
    assert_eq!(t.phi_rad, 0.0);
}

#[test]
fn scenario_a_trim_matches_model_md_check_values() {
    let t = trim(&plant_with(uncertainty_a()), &TrimRequest::default()).unwrap();
    assert_close("Vt", t.vt_m_s, 112.3488, 1e-4);
    assert_close("T", t.thrust_n, 6751.65, 1e-2);
    assert_close("de", t.delta_rad[1].to_degrees(), 2.3524, 1e-4);
    assert_close("dz", t.delta_rad[5].to_degrees(), 0.3232, 1e-4);
    assert_close("Qbar", t.qbar_pa, 4645.7, 0.1);
}

#[test]
fn scenario_b_trim_matches_model_md_check_values() {
    let t = trim(&plant_with(uncertainty_b()), &TrimRequest::default()).unwrap();
    assert_close("Vt", t.vt_m_s, 123.6399, 1e-4);
    assert_close("T", t.thrust_n, 7667.34, 1e-2);
    assert_close("de", t.delta_rad[1].to_degrees(), -0.6620, 1e-4);
    assert_close("dzl", t.delta_rad[5].to_degrees(), -0.0853, 1e-4);
    assert_close("da", t.delta_rad[0].to_degrees(), 1.6847, 1e-4);
    assert_close("dr", t.delta_rad[2].to_degrees(), -3.6555, 1e-4);
    assert_close("phi", t.phi_rad.to_degrees(), -1.1246, 1e-4);
    assert_close("theta", t.theta_rad.to_degrees(), 7.4986, 1e-4);
    let expected_q = [0.99781168, -0.00979292, 0.06538754, 0.00064174];
    for i in 0..4 {
        assert_close("qa", t.state.quat[i], expected_q[i], 1e-8);
    }
}

/// Issue requirement: all six rigid-body derivatives below 1e-9 (SI) at 5000 m, alpha 7.5°,
/// and the trimmed plant held open loop for 10 s stays within 0.05° in alpha and 0.1 m/s in Vt.
#[test]
fn trim_is_an_equilibrium_and_holds_open_loop() {
    for u in [Default::default(), uncertainty_a(), uncertainty_b()] {
        let plant = plant_with(u);
        let t = trim(&plant, &TrimRequest::default()).unwrap();
        for (i, r) in t.residual.iter().enumerate() {
            assert!(r.abs() < 1e-9, "residual {i} = {r:e}");
        }
        // Independently re-evaluate the derivative at the returned state.
        let d = plant.derivative(&t.state, &t.input());
        for (name, v) in [
            ("Vt_dot", d.vt),
            ("alpha_dot", d.alpha),
            ("beta_dot", d.beta),
            ("p_dot", d.p),
            ("q_dot", d.q),
            ("r_dot", d.r),
        ] {
            assert!(v.abs() < 1e-9, "{name} = {v:e}");
        }
        let input = t.input();
        let sys = OpenLoop {
            plant,
            input: move |_t| input,
        };
        let mut x = t.state.to_array();
        let (mut max_da, mut max_dv) = (0.0f64, 0.0f64);
        let out = simulate(
            &sys,
            &mut x,
            0.005,
            steps_for(10.0, 0.005),
            None,
            |_, _, x, _| {
                max_da = max_da.max((x[1] - t.alpha_rad).abs().to_degrees());
                max_dv = max_dv.max((x[0] - t.vt_m_s).abs());
            },
        );
        assert!(out.divergence.is_none());
        assert!(max_da < 0.05, "alpha drifted {max_da} deg");
        assert!(max_dv < 0.1, "Vt drifted {max_dv} m/s");
    }
}

#[test]
fn impossible_trim_is_a_clear_error() {
    let plant = Plant::new(Airframe::builtin());
    // Negative lift at -5°: no level flight exists; Newton must report, not return garbage.
    let e = trim(
        &plant,
        &TrimRequest {
            altitude_m: 5000.0,
            alpha_rad: (-5f64).to_radians(),
        },
    )
    .unwrap_err();
    assert!(matches!(e, TrimError::NotConverged { .. }), "{e}");
    assert!(e.to_string().contains("alpha = -5"), "{e}");
    // A half-weight airframe trims below the engines' idle thrust: infeasible, named.
    let mut spec = Airframe::builtin().spec;
    spec.mass.mass_kg *= 0.5;
    let light = Plant::new(Airframe::from_spec("light.toml", spec).unwrap());
    let e = trim(&light, &TrimRequest::default()).unwrap_err();
    match &e {
        TrimError::Infeasible {
            quantity,
            value,
            min,
            ..
        } => {
            assert!(quantity.contains("thrust"), "{e}");
            assert!(value < min, "{e}");
        }
        other => panic!("expected Infeasible, got {other}"),
    }
    let e = trim(
        &plant,
        &TrimRequest {
            altitude_m: 5000.0,
            alpha_rad: 80f64.to_radians(),
        },
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            TrimError::InvalidRequest {
                field: "alpha_deg",
                ..
            }
        ),
        "{e}"
    );
    let e = trim(
        &plant,
        &TrimRequest {
            altitude_m: f64::NAN,
            alpha_rad: 0.1,
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("altitude_m"), "{e}");
}
