//! Control energy EC (55) of MODEL.md §9 and the commanded control moments it integrates.
//!
//! `EC = ∫ (|Lc||p| + |Mc||q| + |Nc||r|) dt` \[J\], trapezoidal over the samples, with the body-axis
//! moments of the command-filter output u_c under linear effectiveness (choice A15); the same
//! with u_d gives the secondary EC_d.

use crate::model::aero::ControlDerivatives;
use crate::model::airframe::{Airframe, N_ACT};

/// Linear control effectiveness of §9 at one instant: dynamic pressure × area, geometry, the
/// alpha-dependent control derivatives and the thrust per engine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MomentEffectiveness {
    /// `QS = Qbar S` \[N\].
    pub qs_n: f64,
    /// Span b \[m\].
    pub b_m: f64,
    /// Mean chord cbar \[m\].
    pub cbar_m: f64,
    pub cl_da: f64,
    pub cl_dr: f64,
    pub cm_de: f64,
    pub cn_da: f64,
    pub cn_dr: f64,
    /// Cross derivatives of a table build-up (MODEL.md §4.6; zero for the surrogate).
    pub cl_de: f64,
    pub cm_da: f64,
    pub cm_dr: f64,
    pub cn_de: f64,
    /// Thrust per engine T \[N\].
    pub thrust_n: f64,
    /// Nozzle exit distance behind the CG, xT \[m\].
    pub x_t_m: f64,
    /// Lateral nozzle spacing yT \[m\].
    pub y_t_m: f64,
}

impl MomentEffectiveness {
    /// From the airframe geometry, `QS`, the thrust per engine and the control derivatives at
    /// the current alpha (MODEL.md §4.4).
    pub fn new(af: &Airframe, qs_n: f64, thrust_n: f64, cd: &ControlDerivatives) -> Self {
        Self {
            qs_n,
            b_m: af.b,
            cbar_m: af.cbar,
            cl_da: cd.cl_da,
            cl_dr: cd.cl_dr,
            cm_de: cd.cm_de,
            cn_da: cd.cn_da,
            cn_dr: cd.cn_dr,
            cl_de: cd.cl_de,
            cm_da: cd.cm_da,
            cm_dr: cd.cm_dr,
            cn_de: cd.cn_de,
            thrust_n,
            x_t_m: af.x_t,
            y_t_m: af.y_t,
        }
    }

    /// Commanded body moments `[Lc, Mc, Nc]` \[N m\] of an actuator command `u` \[rad\] (§9):
    /// `Lc = QS b (Cl_da u_a + Cl_dr u_r) + (T yT/2)(u_zl − u_zr)`,
    /// `Mc = QS cbar Cm_de u_e − T xT (u_zl + u_zr)`,
    /// `Nc = QS b (Cn_da u_a + Cn_dr u_r) − T xT (u_yl + u_yr)`; a table build-up's cross
    /// derivatives (`Cl_de`, `Cm_da`, `Cm_dr`, `Cn_de`, §4.6) add their terms, which are zero
    /// for the surrogate.
    #[inline]
    pub fn moments(&self, u: &[f64; N_ACT]) -> [f64; 3] {
        let [ua, ue, ur, uyl, uyr, uzl, uzr] = *u;
        let qsb = self.qs_n * self.b_m;
        let qsc = self.qs_n * self.cbar_m;
        let t = self.thrust_n;
        [
            qsb * (self.cl_da * ua + self.cl_de * ue + self.cl_dr * ur)
                + 0.5 * t * self.y_t_m * (uzl - uzr),
            qsc * self.cm_de * ue + qsc * (self.cm_da * ua + self.cm_dr * ur)
                - t * self.x_t_m * (uzl + uzr),
            qsb * (self.cn_da * ua + self.cn_de * ue + self.cn_dr * ur)
                - t * self.x_t_m * (uyl + uyr),
        ]
    }
}

/// The EC integrand `|L||p| + |M||q| + |N||r|` \[W\].
#[inline]
pub fn control_power(moment_nm: &[f64; 3], rates_rad_s: &[f64; 3]) -> f64 {
    moment_nm
        .iter()
        .zip(rates_rad_s)
        .map(|(m, w)| m.abs() * w.abs())
        .sum()
}

/// Trapezoidal integral of a sampled power, streaming (O(1) memory).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrapezoidIntegral {
    previous: Option<(f64, f64)>,
    integral: f64,
}

impl TrapezoidIntegral {
    /// Add the value `y` at time `t` \[s\] (times strictly increasing).
    #[inline]
    pub fn push(&mut self, t: f64, y: f64) {
        if let Some((t0, y0)) = self.previous {
            self.integral += 0.5 * (t - t0) * (y0 + y);
        }
        self.previous = Some((t, y));
    }

    /// The integral so far (0 with fewer than two samples).
    pub fn value(&self) -> f64 {
        self.integral
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{aero, propulsion};

    #[test]
    fn thrust_part_equals_the_linearised_nozzle_moments() {
        let af = Airframe::builtin();
        let cd = aero::control_derivatives(0.3);
        let e = MomentEffectiveness::new(&af, 1.2e5, 2.0e4, &cd);
        let u = [0.01, -0.02, 0.03, 0.05, -0.04, 0.07, 0.02];
        let m = e.moments(&u);
        let lin = propulsion::linear(&af, 2.0e4, u[3], u[4], u[5], u[6]).moment;
        let qsb = 1.2e5 * af.b;
        let expected = [
            qsb * (cd.cl_da * u[0] + cd.cl_dr * u[2]) + lin.x,
            1.2e5 * af.cbar * cd.cm_de * u[1] + lin.y,
            qsb * (cd.cn_da * u[0] + cd.cn_dr * u[2]) + lin.z,
        ];
        for i in 0..3 {
            assert!((m[i] - expected[i]).abs() <= 1e-9 * expected[i].abs().max(1.0));
        }
    }

    #[test]
    fn trapezoid_is_exact_for_a_linear_function() {
        let mut acc = TrapezoidIntegral::default();
        for k in 0..=10 {
            let t = 0.1 * k as f64;
            acc.push(t, 3.0 * t + 1.0);
        }
        assert!((acc.value() - (1.5 + 1.0)).abs() < 1e-12);
    }
}
