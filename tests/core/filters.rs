//! Second-order filter (MODEL.md §5.5) and the limited command filter (29), integrated with the
//! bench's RK4.

use crate::common;
use common::*;
use flightbench::control::filters::{
    at_rest, LimitedCommandFilter, SecondOrderFilter, COMMAND_FILTER_WN_RAD_S, COMMAND_FILTER_ZETA,
};
use flightbench::model::{Airframe, N_ACT};
use flightbench::sim::{rk4_step, System};
use std::f64::consts::PI;

/// One second-order filter with a constant input.
struct Step {
    filter: SecondOrderFilter,
    input: f64,
}

impl System<2> for Step {
    type Output = ();
    fn evaluate(&self, t: f64, x: &[f64; 2], dx: &mut [f64; 2]) {
        self.derivative(t, x, dx)
    }
    fn state_names(&self) -> [&'static str; 2] {
        ["y", "y_dot"]
    }
    fn derivative(&self, _t: f64, x: &[f64; 2], dx: &mut [f64; 2]) {
        let (d, dd) = self.filter.derivative(x[0], x[1], self.input);
        dx[0] = d;
        dx[1] = dd;
    }
}

/// Unit step response of an underdamped second-order filter from rest at 0:
/// `y(t) = 1 − e^(−zeta wn t) (cos wd t + zeta/sqrt(1 − zeta²) sin wd t)`, `wd = wn sqrt(1 − zeta²)`.
fn analytic_step(zeta: f64, wn: f64, t: f64) -> (f64, f64) {
    let root = (1.0 - zeta * zeta).sqrt();
    let wd = wn * root;
    let decay = (-zeta * wn * t).exp();
    let (s, c) = (wd * t).sin_cos();
    let y = 1.0 - decay * (c + zeta / root * s);
    // y_dot = (wn / sqrt(1 − zeta²)) e^(−zeta wn t) sin wd t.
    let y_dot = wn / root * decay * s;
    (y, y_dot)
}

/// Max |error| of y and y_dot against the analytic step response over [0, t_end].
fn step_error(h: f64, t_end: f64) -> (f64, f64) {
    let sys = Step {
        filter: SecondOrderFilter::new(0.8, 30.0),
        input: 1.0,
    };
    let (y0, yd0) = at_rest(0.0);
    let mut x = [y0, yd0];
    let n = (t_end / h).round() as usize;
    let (mut ey, mut ed) = (0.0f64, 0.0f64);
    for k in 0..n {
        rk4_step(&sys, k as f64 * h, &mut x, h);
        let (y, yd) = analytic_step(0.8, 30.0, (k + 1) as f64 * h);
        ey = ey.max((x[0] - y).abs());
        ed = ed.max((x[1] - yd).abs());
    }
    (ey, ed)
}

#[test]
fn step_response_matches_analytic_underdamped_solution() {
    let (ey, ed) = step_error(1e-3, 1.0);
    assert!(ey < 1e-8, "max |y − y_exact| = {ey:e}");
    // y_dot has the scale wn: the same relative accuracy.
    assert!(ed < 30.0 * 1e-8, "max |y_dot − y_dot_exact| = {ed:e}");
    // The analytic overshoot exp(−pi zeta / sqrt(1 − zeta²)) at t = pi/wd, as a sanity check of
    // the formula itself.
    let t_peak = PI / (30.0 * 0.6);
    let (y_peak, yd_peak) = analytic_step(0.8, 30.0, t_peak);
    assert_close("peak", y_peak, 1.0 + (-PI * 0.8 / 0.6f64).exp(), 1e-14);
    assert_close("y_dot at peak", yd_peak, 0.0, 1e-12);
}

#[test]
fn step_response_error_is_fourth_order_in_h() {
    let (e1, _) = step_error(2e-3, 1.0);
    let (e2, _) = step_error(1e-3, 1.0);
    let ratio = e1 / e2;
    assert!(
        (12.0..20.0).contains(&ratio),
        "halving h should divide the error by ≈16, got {ratio} ({e1:e} → {e2:e})"
    );
}

/// The seven command filters (29) driven by a prescribed `u_d(t)`;
/// state `[u_c (7), u_c_dot (7)]`.
struct Limited<F: Fn(f64) -> [f64; N_ACT]> {
    filter: LimitedCommandFilter,
    u_d: F,
}

impl<F: Fn(f64) -> [f64; N_ACT]> System<14> for Limited<F> {
    type Output = ();
    fn evaluate(&self, t: f64, x: &[f64; 14], dx: &mut [f64; 14]) {
        self.derivative(t, x, dx)
    }
    fn state_names(&self) -> [&'static str; 14] {
        [
            "uc_da", "uc_de", "uc_dr", "uc_dyl", "uc_dyr", "uc_dzl", "uc_dzr", "ucd_da", "ucd_de",
            "ucd_dr", "ucd_dyl", "ucd_dyr", "ucd_dzl", "ucd_dzr",
        ]
    }
    fn derivative(&self, t: f64, x: &[f64; 14], dx: &mut [f64; 14]) {
        let mut uc = [0.0; N_ACT];
        let mut ucd = [0.0; N_ACT];
        uc.copy_from_slice(&x[..N_ACT]);
        ucd.copy_from_slice(&x[N_ACT..]);
        let (d, dd) = self.filter.derivative(&uc, &ucd, &(self.u_d)(t));
        dx[..N_ACT].copy_from_slice(&d);
        dx[N_ACT..].copy_from_slice(&dd);
    }
}

/// Extremes of one run: per channel max |u_c|, max |u_c_dot|, and the whole trajectory's
/// max |u_c − u_d| over t ≥ t_skip.
struct Extremes {
    max_uc: [f64; N_ACT],
    max_ucd: [f64; N_ACT],
    max_err_after: [f64; N_ACT],
}

fn run_limited(
    filter: LimitedCommandFilter,
    u0: [f64; N_ACT],
    u_d: impl Fn(f64) -> [f64; N_ACT],
    h: f64,
    t_end: f64,
    t_skip: f64,
) -> Extremes {
    let sys = Limited { filter, u_d };
    let (uc0, ucd0) = LimitedCommandFilter::initial(u0);
    let mut x = [0.0; 14];
    x[..N_ACT].copy_from_slice(&uc0);
    x[N_ACT..].copy_from_slice(&ucd0);
    let mut ex = Extremes {
        max_uc: [0.0; N_ACT],
        max_ucd: [0.0; N_ACT],
        max_err_after: [0.0; N_ACT],
    };
    let n = (t_end / h).round() as usize;
    for k in 0..n {
        rk4_step(&sys, k as f64 * h, &mut x, h);
        let t = (k + 1) as f64 * h;
        let ud = (sys.u_d)(t);
        for i in 0..N_ACT {
            ex.max_uc[i] = ex.max_uc[i].max(x[i].abs());
            ex.max_ucd[i] = ex.max_ucd[i].max(x[N_ACT + i].abs());
            if t >= t_skip {
                ex.max_err_after[i] = ex.max_err_after[i].max((x[i] - ud[i]).abs());
            }
        }
    }
    ex
}

fn table1_filter() -> LimitedCommandFilter {
    LimitedCommandFilter::from_airframe(&Airframe::builtin())
}

/// Check both limits of one run: `|u_c_dot| ≤ R` up to rounding (the exact-solution bound is
/// preserved by RK4, see `rk4_lag_update_is_a_convex_combination`), and `|u_c| ≤ M + overshoot`.
fn assert_within_limits(what: &str, f: &LimitedCommandFilter, ex: &Extremes) {
    for i in 0..N_ACT {
        let (m, r) = (f.mag_limit_rad[i], f.rate_limit_rad_s[i]);
        assert!(
            ex.max_ucd[i] <= r * (1.0 + 1e-12),
            "{what}: channel {i}: max |u_c_dot| = {:.15e} exceeds R = {r:.15e}",
            ex.max_ucd[i]
        );
        let bound = m + f.overshoots_rad()[i] * (1.0 + 1e-4) + 1e-9;
        assert!(
            ex.max_uc[i] <= bound,
            "{what}: channel {i}: max |u_c| = {:.12e} exceeds M + overshoot = {bound:.12e}",
            ex.max_uc[i]
        );
    }
}

#[test]
fn large_steps_respect_rate_limit_and_overshoot_bound() {
    let f = table1_filter();
    let m = f.mag_limit_rad;
    for (from, to) in [(0.0, 5.0), (0.0, -1.0), (1.0, -1.0), (-0.5, 3.0)] {
        let u0 = m.map(|mi| from * mi);
        let ex = run_limited(f, u0, |_| m.map(|mi| to * mi), 1e-3, 2.0, 2.0);
        assert_within_limits(&format!("step {from} M → {to} M"), &f, &ex);
        for (i, &mi) in m.iter().enumerate() {
            // The rate limit is actually reached in these large steps.
            assert!(
                ex.max_ucd[i] >= 0.999 * f.rate_limit_rad_s[i],
                "channel {i}"
            );
            // And the overshoot bound is attained, i.e. it is the true worst case, not slack
            // (to 0.2 %: u_c_dot approaches R like e^(−2 zeta wn t), so on the shortest travel
            // it is still ≈ 3e-4 R short of R when the linear zone is entered).
            let over = ex.max_uc[i] - mi;
            assert_rel(
                &format!("step {from}→{to} overshoot channel {i}"),
                over,
                f.overshoots_rad()[i],
                2e-3,
                0.0,
            );
        }
    }
}

#[test]
fn overshoot_is_small_compared_with_the_limit() {
    // Documented size for Table 1: below 0.13° (dr at 120°/s) and below 0.6 % of M.
    let f = table1_filter();
    for (i, o) in f.overshoots_rad().into_iter().enumerate() {
        assert!(o.to_degrees() < 0.15, "channel {i}: {}°", o.to_degrees());
        assert!(o < 0.006 * f.mag_limit_rad[i], "channel {i}");
    }
}

#[test]
fn small_step_has_the_linear_overshoot() {
    // A step so small that S_R never acts: the classic overshoot exp(−pi zeta/sqrt(1 − zeta²)).
    let f = table1_filter();
    let s = 1e-3; // k s = 0.019 rad/s << R
    let ex = run_limited(f, [0.0; N_ACT], |_| [s; N_ACT], 1e-4, 0.5, 0.5);
    let expected = s * (1.0 + (-PI * 0.8 / 0.6f64).exp());
    for i in 0..N_ACT {
        assert_rel("linear peak", ex.max_uc[i], expected, 1e-6, 0.0);
    }
}

#[test]
fn fast_sinusoids_respect_rate_limit_and_overshoot_bound() {
    let f = table1_filter();
    let m = f.mag_limit_rad;
    for hz in [0.5, 1.0, 2.0, 5.0, 10.0] {
        for amp in [0.5, 1.0, 1.05, 2.0, 5.0] {
            let w = 2.0 * PI * hz;
            let ex = run_limited(
                f,
                [0.0; N_ACT],
                |t| m.map(|mi| amp * mi * (w * t).sin()),
                1e-3,
                3.0,
                3.0,
            );
            assert_within_limits(&format!("{amp} M at {hz} Hz"), &f, &ex);
        }
    }
}

#[test]
fn rate_limit_holds_at_the_bench_step() {
    // The same property with h = 5 ms, the step of every closed-loop run (MODEL.md §7).
    let f = table1_filter();
    let m = f.mag_limit_rad;
    let ex = run_limited(
        f,
        [0.0; N_ACT],
        |t| m.map(|mi| 3.0 * mi * (2.0 * PI * 4.0 * t).sin()),
        5e-3,
        3.0,
        3.0,
    );
    for i in 0..N_ACT {
        assert!(ex.max_ucd[i] <= f.rate_limit_rad_s[i] * (1.0 + 1e-12));
        assert!(ex.max_ucd[i] >= 0.99 * f.rate_limit_rad_s[i]);
    }
}

/// RK4 applied to `x_dot = a/h (g(stage) − x)` gives
/// `x1 = P(a) x0 + w1 g1 + w2 g2 + w3 g3 + w4 g4` with `P(a) = 1 − a + a²/2 − a³/6 + a⁴/24` and
/// `w1 = a/6 − a²/6 + a³/12 − a⁴/24`, `w2 = a/3 − a²/6 + a³/12`, `w3 = a/3 − a²/6`, `w4 = a/6`.
/// They sum to 1; when all are ≥ 0 the update is a convex combination, so `|x1| ≤ max(|x0|, R)`
/// whenever every stage target `g_i = S_R(…)` lies in `[−R, R]`. Checked here against rk4_step
/// itself and for `a = 2 zeta wn h` at h = 1 ms and 5 ms.
#[test]
fn rk4_lag_update_is_a_convex_combination() {
    struct Lag {
        lambda: f64,
        g: [f64; 4],
    }
    impl System<1> for Lag {
        type Output = ();
        fn evaluate(&self, t: f64, x: &[f64; 1], dx: &mut [f64; 1]) {
            self.derivative(t, x, dx)
        }
        fn state_names(&self) -> [&'static str; 1] {
            ["x"]
        }
        fn derivative(&self, t: f64, x: &[f64; 1], dx: &mut [f64; 1]) {
            // Stage times are 0, h/2, h/2, h (h = 1 ms); the two mid stages share a target.
            let g = if t == 0.0 {
                self.g[0]
            } else if t < 1e-3 {
                self.g[1]
            } else {
                self.g[3]
            };
            dx[0] = self.lambda * (g - x[0]);
        }
    }
    let weights = |a: f64| {
        let p = 1.0 - a + a * a / 2.0 - a.powi(3) / 6.0 + a.powi(4) / 24.0;
        [
            p,
            a / 6.0 - a * a / 6.0 + a.powi(3) / 12.0 - a.powi(4) / 24.0,
            a / 3.0 - a * a / 6.0 + a.powi(3) / 12.0,
            a / 3.0 - a * a / 6.0,
            a / 6.0,
        ]
    };
    let lambda = 2.0 * COMMAND_FILTER_ZETA * COMMAND_FILTER_WN_RAD_S;
    let h = 1e-3;
    let a = lambda * h;
    let w = weights(a);
    let sys = Lag {
        lambda,
        g: [0.3, -0.7, -0.7, 0.9],
    };
    let mut x = [0.2];
    rk4_step(&sys, 0.0, &mut x, h);
    let expected = w[0] * 0.2 + w[1] * 0.3 + (w[2] + w[3]) * -0.7 + w[4] * 0.9;
    assert_close("RK4 lag update", x[0], expected, 1e-15);
    for h in [1e-3, 5e-3] {
        let w = weights(lambda * h);
        assert_close("weights sum", w.iter().sum::<f64>(), 1.0, 1e-15);
        assert!(w.iter().all(|&wi| wi > 0.0), "h = {h}: {w:?}");
    }
}

#[test]
fn tracks_a_slow_sine_with_the_analytic_lag() {
    // 5° amplitude at 0.1 Hz on every channel: the limits never act, so the error is the
    // second-order filter's steady-state lag |1 − H(jw)| A, H = wn²/(wn² − w² + 2j zeta wn w),
    // which is ≈ (2 zeta/wn) max|u_dot|.
    let f = table1_filter();
    let a = 5f64.to_radians();
    let w = 2.0 * PI * 0.1;
    let ex = run_limited(
        f,
        [0.0; N_ACT],
        |t| [a * (w * t).sin(); N_ACT],
        1e-3,
        20.0,
        1.0,
    );
    let (zeta, wn) = (COMMAND_FILTER_ZETA, COMMAND_FILTER_WN_RAD_S);
    let lag_bound = 2.0 * zeta / wn * a * w;
    let (re, im) = (wn * wn - w * w, 2.0 * zeta * wn * w);
    let den = re * re + im * im;
    // 1 − H = (−w² + 2j zeta wn w)/(wn² − w² + 2j zeta wn w)
    let (nr, ni) = (-w * w, im);
    let one_minus_h =
        (((nr * re + ni * im) / den).powi(2) + ((ni * re - nr * im) / den).powi(2)).sqrt();
    let steady = one_minus_h * a;
    for i in 0..N_ACT {
        let e = ex.max_err_after[i];
        assert!(e <= lag_bound * 1.01, "channel {i}: {e:e} > {lag_bound:e}");
        // The start transient (rate 24 1/s) is gone after 1 s: the error is the steady lag.
        assert_rel("steady lag", e, steady, 1e-3, 0.0);
        assert!(ex.max_ucd[i] < 0.1 * f.rate_limit_rad_s[i]);
    }
}
