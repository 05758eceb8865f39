//! Unsteady aerodynamics (MODEL.md §4.5, the paper's eq. (4)).
//!
//! Five first-order states `eta = [eta_Y, eta_Z, eta_l, eta_m, eta_n]` are coefficient
//! increments driven by the angle rates: `eta_dot = h(x) − B(sigma) eta`. The plant and the
//! controller's observer use the same `a_i(alpha)` and `b(alpha)` (the paper treats h and B as
//! known); only the state eta itself is hidden from the controller.

use super::aero::smoothstep;
use std::f64::consts::PI;

/// Number of unsteady states.
pub const N_ETA: usize = 5;

/// Unsteady-model coefficients at one angle of attack.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnsteadyCoefficients {
    /// Gains `[aY, aZ, al, am, an]` per rad (the rates are rad/s).
    pub a: [f64; N_ETA],
    /// Decay rate b(alpha) [1/s].
    pub b: f64,
}

/// Scale factors on the unsteady model (for dispersions); `1.0` and `0.0` shift are nominal.
/// Omitted fields are nominal.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UnsteadyVariation {
    /// Multiplies each `a_i`.
    pub a_scale: [f64; N_ETA],
    /// Multiplies `b`.
    pub b_scale: f64,
    /// Shifts the onset angle of attack of `Su` \[rad\].
    pub onset_shift_rad: f64,
}

impl Default for UnsteadyVariation {
    fn default() -> Self {
        Self {
            a_scale: [1.0; N_ETA],
            b_scale: 1.0,
            onset_shift_rad: 0.0,
        }
    }
}

/// §4.5: `Su = y²(3 − 2y)`, `y = clip((a − 15°)/30°, 0, 1)`; `aY = 0.8 Su`, `aZ = −4.0 Su`,
/// `al = 0.15 Su`, `am = 0.5 Su`, `an = −0.12 Su`, `b = 4 + 16 (1 − Su)`.
pub fn coefficients(alpha: f64, var: &UnsteadyVariation) -> UnsteadyCoefficients {
    let deg = PI / 180.0;
    let lo = 15.0 * deg + var.onset_shift_rad;
    let su = smoothstep(alpha, lo, lo + 30.0 * deg);
    let base = [0.8, -4.0, 0.15, 0.5, -0.12];
    let mut a = [0.0; N_ETA];
    for i in 0..N_ETA {
        a[i] = base[i] * su * var.a_scale[i];
    }
    UnsteadyCoefficients {
        a,
        b: (4.0 + 16.0 * (1.0 - su)) * var.b_scale,
    }
}

/// The forcing `h(x) = [aY beta_dot, aZ alpha_dot, al beta_dot, am alpha_dot, an beta_dot]` (§4.5).
#[inline]
pub fn forcing(c: &UnsteadyCoefficients, alpha_dot: f64, beta_dot: f64) -> [f64; N_ETA] {
    [
        c.a[0] * beta_dot,
        c.a[1] * alpha_dot,
        c.a[2] * beta_dot,
        c.a[3] * alpha_dot,
        c.a[4] * beta_dot,
    ]
}

/// `eta_dot = h(x) − B(sigma) eta` (§4.5, paper eq. (4)).
#[inline]
pub fn derivative(
    c: &UnsteadyCoefficients,
    alpha_dot: f64,
    beta_dot: f64,
    eta: &[f64; N_ETA],
) -> [f64; N_ETA] {
    let h = forcing(c, alpha_dot, beta_dot);
    let mut d = [0.0; N_ETA];
    for i in 0..N_ETA {
        d[i] = h[i] - c.b * eta[i];
    }
    d
}
