//! Actuators (MODEL.md §1, Table 1) and the unsteady aerodynamic model (§4.5) as dynamic systems.

use crate::common;
use common::*;
use flightbench::model::actuators;
use flightbench::model::unsteady::{self, UnsteadyVariation};
use flightbench::model::Airframe;
use flightbench::sim::{simulate, System};

struct Actuators {
    af: Airframe,
    u_c: [f64; 7],
}

impl System<7> for Actuators {
    type Output = ();
    fn evaluate(&self, t: f64, x: &[f64; 7], dx: &mut [f64; 7]) {
        self.derivative(t, x, dx)
    }
    fn state_names(&self) -> [&'static str; 7] {
        flightbench::model::ACTUATOR_NAMES
    }
    fn derivative(&self, _t: f64, x: &[f64; 7], dx: &mut [f64; 7]) {
        *dx = actuators::rates(&self.af, &self.u_c, x);
    }
}

#[test]
fn large_step_moves_at_exactly_the_rate_limit_and_never_exceeds_magnitude() {
    let af = Airframe::builtin();
    // Command every actuator far beyond its magnitude limit.
    let u_c = [1.0; 7];
    let (mag, rate, bw) = (af.act_mag_limit, af.act_rate_limit, af.act_bandwidth);
    let sys = Actuators { af, u_c };
    let mut x = [0.0; 7];
    let h = 0.005;
    simulate(&sys, &mut x, h, 400, None, |_, t, x, _| {
        let d = actuators::rates(&sys.af, &u_c, x);
        for i in 0..7 {
            assert!(
                x[i] <= mag[i],
                "actuator {i} exceeds magnitude at t={t}: {}",
                x[i]
            );
            assert!(
                d[i].abs() <= rate[i] * (1.0 + 1e-12),
                "actuator {i} exceeds rate"
            );
            // While the lag target is farther than R/w_a, the motion is exactly at the rate limit.
            let t_sat = (mag[i] - rate[i] / bw[i]) / rate[i];
            if t < t_sat - 1e-9 {
                assert_close(&format!("delta[{i}] at t={t}"), x[i], rate[i] * t, 1e-12);
            }
        }
    });
    for i in 0..7 {
        assert_close(&format!("delta[{i}] final"), x[i], mag[i], 1e-6);
    }
}

#[test]
fn small_command_follows_first_order_lag_with_table_1_bandwidth() {
    let af = Airframe::builtin();
    let u_c = [0.5f64.to_radians(); 7];
    let bw = af.act_bandwidth;
    let sys = Actuators { af, u_c };
    let mut x = [0.0; 7];
    simulate(&sys, &mut x, 0.001, 500, None, |_, t, x, _| {
        for i in 0..7 {
            let exact = u_c[i] * (1.0 - (-bw[i] * t).exp());
            assert_close(&format!("delta[{i}] at t={t}"), x[i], exact, 1e-10);
        }
    });
    // Bandwidths really are those of Table 1.
    assert_eq!(bw, [20.0, 20.0, 20.0, 15.0, 15.0, 15.0, 15.0]);
}

/// alpha, eta as a system with prescribed alpha_dot, beta_dot.
struct Unsteady {
    alpha_dot: f64,
}

impl System<6> for Unsteady {
    type Output = ();
    fn evaluate(&self, t: f64, x: &[f64; 6], dx: &mut [f64; 6]) {
        self.derivative(t, x, dx)
    }
    fn state_names(&self) -> [&'static str; 6] {
        ["alpha", "eta_y", "eta_z", "eta_l", "eta_m", "eta_n"]
    }
    fn derivative(&self, _t: f64, x: &[f64; 6], dx: &mut [f64; 6]) {
        let c = unsteady::coefficients(x[0], &UnsteadyVariation::default());
        let eta = [x[1], x[2], x[3], x[4], x[5]];
        let d = unsteady::derivative(&c, self.alpha_dot, 0.5 * self.alpha_dot, &eta);
        dx[0] = self.alpha_dot;
        dx[1..].copy_from_slice(&d);
    }
}

#[test]
fn eta_decays_with_rate_b_when_alpha_is_held() {
    for (alpha_deg, b_expected) in [(7.5, 20.0), (30.0, 12.0), (50.0, 4.0)] {
        let alpha = f64::to_radians(alpha_deg);
        let c = unsteady::coefficients(alpha, &UnsteadyVariation::default());
        assert_close("b", c.b, b_expected, 1e-12);
        let sys = Unsteady { alpha_dot: 0.0 };
        let eta0 = [0.1, -0.2, 0.05, 0.03, -0.04];
        let mut x = [alpha, eta0[0], eta0[1], eta0[2], eta0[3], eta0[4]];
        simulate(&sys, &mut x, 0.001, 1000, None, |_, t, x, _| {
            for i in 0..5 {
                let exact = eta0[i] * (-b_expected * t).exp();
                assert_close(&format!("eta[{i}] t={t}"), x[i + 1], exact, 1e-9);
            }
        });
    }
}

#[test]
fn eta_approaches_quasi_steady_value_during_a_pitch_ramp() {
    // Above 45° a_i and b are constant: eta_i -> (a_i / b) * rate.
    let rate = 20f64.to_radians();
    let sys = Unsteady { alpha_dot: rate };
    let mut x = [46f64.to_radians(), 0.0, 0.0, 0.0, 0.0, 0.0];
    simulate(&sys, &mut x, 0.001, 2000, None, |_, _, _, _| {});
    let c = unsteady::coefficients(x[0], &UnsteadyVariation::default());
    let rates = [0.5 * rate, rate, 0.5 * rate, rate, 0.5 * rate];
    for i in 0..5 {
        let qs = c.a[i] / c.b * rates[i];
        assert_rel(&format!("eta[{i}]"), x[i + 1], qs, 1e-3, 1e-12);
    }
    // MODEL.md §4.5: ΔCZ ≈ −0.35 at a 20°/s pitch-up above 45°.
    assert_close("eta_Z", x[2], -0.349, 1e-3);
    // Below 15° the unsteady model is inactive.
    let low = unsteady::coefficients(10f64.to_radians(), &UnsteadyVariation::default());
    assert!(low.a.iter().all(|a| *a == 0.0));
}
