//! Second-order reference and command filters (MODEL.md §5.5, eq. (29)).
//!
//! The bench integrates the plant and every controller state in one flat state vector with one
//! RK4 loop (MODEL.md §7), so nothing here integrates itself: each filter is a `Copy` set of
//! parameters with pure derivative functions of plain `f64` values and arrays. The caller stores
//! `(y, y_dot)` in its state vector, asks for `(y_dot, y_ddot)` at every RK4 stage, and uses the
//! initialisation helpers for `t = 0`.
//!
//! Two filters:
//!
//! * [`SecondOrderFilter`], `y_ddot = −2 zeta wn y_dot − wn² (y − input)` (§5.5): the reference
//!   models (`zeta = 0.9`, `wn = 3 rad/s`) and the unlimited virtual-control command filter
//!   (`zeta = 0.8`, `wn = 30 rad/s`, choice A10).
//! * [`LimitedCommandFilter`], eq. (29), one channel per actuator:
//!   `u_c_ddot = 2 zeta wn [ S_R( (wn/(2 zeta)) (S_M(u_d) − u_c) ) − u_c_dot ]`.
//!
//! What the limits of (29) guarantee: `u_c_dot` obeys a first-order lag of rate `2 zeta wn`
//! toward a target inside `[−R, R]`, so `|u_c_dot| ≤ R` holds for all time if it holds at the
//! start (also after an RK4 step, whose update is a non-negative combination of the start value
//! and the stage targets for `2 zeta wn h` well inside the stability region). `u_c` itself is
//! only driven toward `S_M(u_d)`; with `zeta < 1` it overshoots that target slightly after a
//! rate-limited approach ([`LimitedCommandFilter::overshoots_rad`]), so `|u_c|` may exceed `M` by
//! that amount. The actuator applies its own `S_M` to `u_c` (§1), which keeps `|delta| ≤ M`.

use crate::config::{ConfigError, Validator};
use crate::model::actuators::sat;
use crate::model::airframe::{Airframe, N_ACT};
use serde::{Deserialize, Serialize};

/// Damping of the command filters (29) and of the virtual-control filter (§5.5, A10).
pub const COMMAND_FILTER_ZETA: f64 = 0.8;
/// Natural frequency of the command filters (29) and of the virtual-control filter \[rad/s\].
pub const COMMAND_FILTER_WN_RAD_S: f64 = 30.0;
/// Damping of the reference models (§5.5, A9).
pub const REFERENCE_ZETA: f64 = 0.9;
/// Natural frequency of the reference models \[rad/s\] (§5.5, A9).
pub const REFERENCE_WN_RAD_S: f64 = 3.0;

/// Second-order filter `F(wn, zeta, input)` of MODEL.md §5.5:
/// `y_ddot = −2 zeta wn y_dot − wn² (y − input)`, outputs `y`, `y_dot`.
///
/// Unit-agnostic: `y` and `input` share whatever unit the caller uses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SecondOrderFilter {
    /// Damping ratio (> 0).
    pub zeta: f64,
    /// Natural frequency \[rad/s\] (> 0).
    pub wn_rad_s: f64,
}

impl SecondOrderFilter {
    /// Reference model of §5.5: `zeta = 0.9`, `wn = 3 rad/s`.
    pub const REFERENCE: Self = Self {
        zeta: REFERENCE_ZETA,
        wn_rad_s: REFERENCE_WN_RAD_S,
    };
    /// Virtual-control command filter of §5.5 (A10): `zeta = 0.8`, `wn = 30 rad/s`, no limits.
    pub const COMMAND: Self = Self {
        zeta: COMMAND_FILTER_ZETA,
        wn_rad_s: COMMAND_FILTER_WN_RAD_S,
    };

    /// A filter with the given damping and natural frequency \[rad/s\].
    pub const fn new(zeta: f64, wn_rad_s: f64) -> Self {
        Self { zeta, wn_rad_s }
    }

    /// `y_ddot = −2 zeta wn y_dot − wn² (y − input)` (§5.5).
    #[inline]
    pub fn acceleration(&self, y: f64, y_dot: f64, input: f64) -> f64 {
        let wn = self.wn_rad_s;
        -2.0 * self.zeta * wn * y_dot - wn * wn * (y - input)
    }

    /// State derivative `(y_dot, y_ddot)` of the filter state `(y, y_dot)` driven by `input`.
    #[inline]
    pub fn derivative(&self, y: f64, y_dot: f64, input: f64) -> (f64, f64) {
        (y_dot, self.acceleration(y, y_dot, input))
    }

    /// [`Self::derivative`] for `N` independent channels with the same parameters; returns
    /// `(y_dot, y_ddot)`.
    #[inline]
    pub fn derivative_n<const N: usize>(
        &self,
        y: &[f64; N],
        y_dot: &[f64; N],
        input: &[f64; N],
    ) -> ([f64; N], [f64; N]) {
        let mut y_ddot = [0.0; N];
        for i in 0..N {
            y_ddot[i] = self.acceleration(y[i], y_dot[i], input[i]);
        }
        (*y_dot, y_ddot)
    }

    /// Validate the parameters (`zeta > 0`, `wn > 0`, both finite); `field` is the path of this
    /// filter in the caller's document (errors name `field.zeta`, `field.wn_rad_s`).
    pub fn validate(&self, v: &Validator, field: &str) -> Result<(), ConfigError> {
        v.positive(&format!("{field}.zeta"), self.zeta)?;
        v.positive(&format!("{field}.wn_rad_s"), self.wn_rad_s)?;
        Ok(())
    }
}

/// Filter state at rest at `value`: `(y, y_dot) = (value, 0)` (the initialisation of §5.5 and
/// A11: "command filters start at their input", reference models "at rest at the initial value").
#[inline]
pub const fn at_rest(value: f64) -> (f64, f64) {
    (value, 0.0)
}

/// [`at_rest`] for `N` channels: `(values, 0)`.
#[inline]
pub(crate) const fn at_rest_n<const N: usize>(values: [f64; N]) -> ([f64; N], [f64; N]) {
    (values, [0.0; N])
}

/// Acceleration of one channel of the magnitude- and rate-limited command filter, eq. (29):
/// `u_c_ddot = 2 zeta wn [ S_R( (wn/(2 zeta)) (S_M(u_d) − u_c) ) − u_c_dot ]`, with magnitude
/// limit `mag_limit` (M, same unit as `u_c`) and rate limit `rate_limit` (R, per second).
#[inline]
pub(crate) fn limited_acceleration(
    filter: &SecondOrderFilter,
    mag_limit: f64,
    rate_limit: f64,
    u_c: f64,
    u_c_dot: f64,
    u_d: f64,
) -> f64 {
    let two_zeta_wn = 2.0 * filter.zeta * filter.wn_rad_s;
    let gain = filter.wn_rad_s / (2.0 * filter.zeta);
    let rate_target = sat(gain * (sat(u_d, mag_limit) - u_c), rate_limit);
    two_zeta_wn * (rate_target - u_c_dot)
}

/// The command filter (29) for the seven actuators (order da, de, dr, dyl, dyr, dzl, dzr),
/// with the magnitude and rate limits of Table 1 (MODEL.md §1, §5.6).
///
/// Without active limits it is exactly [`SecondOrderFilter`] with the same parameters:
/// `2 zeta wn · (wn/(2 zeta)) = wn²`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitedCommandFilter {
    /// Damping and natural frequency (0.8, 30 rad/s in MODEL.md §5.6).
    pub dynamics: SecondOrderFilter,
    /// Magnitude limits M_i \[rad\] (> 0).
    pub mag_limit_rad: [f64; N_ACT],
    /// Rate limits R_i \[rad/s\] (> 0).
    pub rate_limit_rad_s: [f64; N_ACT],
}

impl LimitedCommandFilter {
    /// Filter (29) with `zeta = 0.8`, `wn = 30 rad/s` and the given limits.
    pub const fn new(mag_limit_rad: [f64; N_ACT], rate_limit_rad_s: [f64; N_ACT]) -> Self {
        Self {
            dynamics: SecondOrderFilter::COMMAND,
            mag_limit_rad,
            rate_limit_rad_s,
        }
    }

    /// Filter (29) with the airframe's actuator limits (Table 1).
    pub fn from_airframe(af: &Airframe) -> Self {
        Self::new(af.act_mag_limit, af.act_rate_limit)
    }

    /// Initial state of §5.6 / A11: `u_c(0) = delta(0)`, `u_c_dot(0) = 0`.
    #[inline]
    pub const fn initial(delta0_rad: [f64; N_ACT]) -> ([f64; N_ACT], [f64; N_ACT]) {
        at_rest_n(delta0_rad)
    }

    /// State derivative `(u_c_dot, u_c_ddot)` of all seven channels driven by the nominal
    /// control `u_d` \[rad\] (eq. (29)).
    #[inline]
    pub fn derivative(
        &self,
        u_c: &[f64; N_ACT],
        u_c_dot: &[f64; N_ACT],
        u_d: &[f64; N_ACT],
    ) -> ([f64; N_ACT], [f64; N_ACT]) {
        let mut u_c_ddot = [0.0; N_ACT];
        for i in 0..N_ACT {
            u_c_ddot[i] = limited_acceleration(
                &self.dynamics,
                self.mag_limit_rad[i],
                self.rate_limit_rad_s[i],
                u_c[i],
                u_c_dot[i],
                u_d[i],
            );
        }
        (*u_c_dot, u_c_ddot)
    }

    /// How far `u_c` of each channel overshoots its magnitude-limited target after a
    /// rate-limited approach \[rad\]: the largest overshoot of (29) (a step to or beyond the
    /// limit; the tests show no step or sinusoid exceeds it).
    ///
    /// Derivation: once `|S_M(u_d) − u_c| < R/k` (`k = wn/(2 zeta)`) the filter is linear. A
    /// rate-limited approach at `u_c_dot = R` enters that zone at error `e0 = R/k` with
    /// `e_dot = −k e0`; the free response `e(t) = e0 e^(−zeta wn t)(cos wd t + b sin wd t)`,
    /// `wd = wn sqrt(1 − zeta²)`, `b = (zeta wn − k)/wd`, has its first minimum
    /// `−e0 sqrt(1 + b²) sqrt(1 − zeta²) e^(−zeta wn t*)` at `wd t* = pi − atan(zeta wn/wd) + atan b`.
    /// For `zeta = 0.8`: `0.022353 · R/k` (1.66e-3 rad for R = 80°/s). Zero for `zeta ≥ 1`.
    pub fn overshoots_rad(&self) -> [f64; N_ACT] {
        self.rate_limit_rad_s
            .map(|r| overshoot_after_rate_limit(&self.dynamics, r))
    }

    /// Validate parameters and limits; `field` names this filter in the caller's document.
    pub fn validate(&self, v: &Validator, field: &str) -> Result<(), ConfigError> {
        self.dynamics.validate(v, field)?;
        for i in 0..N_ACT {
            v.positive(
                &format!("{field}.mag_limit_rad[{i}]"),
                self.mag_limit_rad[i],
            )?;
            v.positive(
                &format!("{field}.rate_limit_rad_s[{i}]"),
                self.rate_limit_rad_s[i],
            )?;
        }
        Ok(())
    }
}

/// Overshoot of `u_c` beyond a held target after a rate-limited approach at rate `rate_limit`
/// (see [`LimitedCommandFilter::overshoots_rad`]); 0 for `zeta ≥ 1` (no oscillatory mode, and the
/// entry velocity `k e0` is below the slow mode's `e0 wn/(zeta + sqrt(zeta² − 1))`).
pub(crate) fn overshoot_after_rate_limit(filter: &SecondOrderFilter, rate_limit: f64) -> f64 {
    let (zeta, wn) = (filter.zeta, filter.wn_rad_s);
    if zeta.is_nan() || zeta <= 0.0 || zeta >= 1.0 {
        return 0.0;
    }
    let k = wn / (2.0 * zeta);
    let e0 = rate_limit / k;
    let root = (1.0 - zeta * zeta).sqrt();
    let wd = wn * root;
    let sigma = zeta * wn;
    let b = (sigma - k) / wd;
    let wd_t = std::f64::consts::PI - (sigma / wd).atan() + b.atan();
    e0 * (1.0 + b * b).sqrt() * root * (-sigma * wd_t / wd).exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limited_filter_equals_linear_filter_inside_the_limits() {
        let f = LimitedCommandFilter::new([1.0; N_ACT], [100.0; N_ACT]);
        let lin = SecondOrderFilter::COMMAND;
        let u_c = [0.1, -0.3, 0.0, 0.2, 0.5, -0.5, 0.0];
        let u_c_dot = [0.2, 1.0, 0.0, -1.0, 0.3, 0.0, 2.0];
        let u_d = [0.15, -0.2, 0.01, 0.25, 0.45, -0.4, 0.1];
        let (d, dd) = f.derivative(&u_c, &u_c_dot, &u_d);
        let (dl, ddl) = lin.derivative_n(&u_c, &u_c_dot, &u_d);
        assert_eq!(d, dl);
        for i in 0..N_ACT {
            let (a, b) = (dd[i], ddl[i]);
            assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{a} vs {b}");
        }
    }

    #[test]
    fn limits_act_on_target_and_rate() {
        let (m, r) = (0.2, 1.0);
        let f = SecondOrderFilter::COMMAND;
        let two_zeta_wn = 2.0 * 0.8 * 30.0;
        // A huge demand is clipped first to M, then the rate target to R.
        assert_eq!(
            limited_acceleration(&f, m, r, 0.0, 0.0, 10.0),
            two_zeta_wn * r
        );
        assert_eq!(
            limited_acceleration(&f, m, r, 0.0, 0.0, -10.0),
            -two_zeta_wn * r
        );
        // At the limit with the demand beyond it there is no further pull.
        assert_eq!(limited_acceleration(&f, m, r, m, 0.0, 10.0), 0.0);
    }

    #[test]
    fn derivative_passes_rate_through_and_initial_state_is_at_rest() {
        let f = SecondOrderFilter::REFERENCE;
        let (y, y_dot) = at_rest(0.3);
        assert_eq!(f.derivative(y, y_dot, 0.3), (0.0, 0.0));
        let (d, dd) = f.derivative_n(&[1.0, 2.0], &[0.5, -0.5], &[1.0, 2.0]);
        assert_eq!(d, [0.5, -0.5]);
        assert!((dd[0] + 2.0 * 0.9 * 3.0 * 0.5).abs() < 1e-15);
        let (uc, ucd) = LimitedCommandFilter::initial([0.01; N_ACT]);
        assert_eq!(uc, [0.01; N_ACT]);
        assert_eq!(ucd, [0.0; N_ACT]);
    }

    #[test]
    fn overshoot_bound_value_and_overdamped_case() {
        let r = 80f64.to_radians();
        let o = overshoot_after_rate_limit(&SecondOrderFilter::COMMAND, r);
        assert!((o / (r / 18.75) - 0.022353).abs() < 1e-6, "{o}");
        assert_eq!(
            overshoot_after_rate_limit(&SecondOrderFilter::new(1.0, 30.0), r),
            0.0
        );
    }

    #[test]
    fn validate_names_field() {
        let v = Validator::new("s.toml");
        let e = SecondOrderFilter::new(0.0, 3.0)
            .validate(&v, "reference")
            .unwrap_err();
        assert!(e.to_string().contains("reference.zeta"), "{e}");
        let mut f = LimitedCommandFilter::new([0.3; N_ACT], [1.0; N_ACT]);
        f.rate_limit_rad_s[4] = -1.0;
        let e = f.validate(&v, "cmd").unwrap_err();
        assert!(e.to_string().contains("cmd.rate_limit_rad_s[4]"), "{e}");
    }
}
