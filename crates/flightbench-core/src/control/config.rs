//! Controller configuration: which scheme (NCEA or the CEA baseline), which compensations are
//! active (the Herbst cases of MODEL.md §5.11), and every gain of MODEL.md §5 with its default.
//!
//! One controller, many configurations: the CEA baseline and the Herbst cases are settings of
//! the same code, never copies of it.

use crate::config::{ConfigError, Validator};
use crate::control::filters::SecondOrderFilter;
use serde::{Deserialize, Serialize};

/// The adaptation scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scheme {
    /// Noncertainty-equivalent: I&I observer (9), (12), (15) and I&I estimators (34)–(41).
    Ncea,
    /// Certainty-equivalent baseline (54): gradient observer and estimators.
    Cea,
}

impl std::fmt::Display for Scheme {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Scheme::Ncea => "ncea",
            Scheme::Cea => "cea",
        })
    }
}

/// Full controller configuration (defaults: MODEL.md §5, NCEA, full compensation).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerConfig {
    pub scheme: Scheme,
    /// Use theta_hat (parameter compensation). `false` = Herbst cases 2 and 3: theta_hat ≡ 0
    /// everywhere and the estimators are not run (§5.11).
    pub compensate_parameters: bool,
    /// Use eta_hat in the control laws (26), (28). `false` = Herbst case 3 (the observer still
    /// runs inside the state filter, §5.11).
    pub compensate_unsteady: bool,
    /// Use the total derivative of D in (37), (41) (§5.8, choice A6); `false` keeps only the
    /// paper's alpha/beta terms.
    pub full_d_dot: bool,
    /// State-filter gains K1 = diag(8, 8) (§5.2).
    pub k1: [f64; 2],
    /// State-filter gains K2 = diag(20, 20, 20) (§5.2).
    pub k2: [f64; 3],
    /// Backstepping gains A1 = diag(3, 3) (§5.6).
    pub a1: [f64; 2],
    /// Backstepping gains A2 = diag(6, 6, 6) (§5.6).
    pub a2: [f64; 3],
    /// I&I observer gain gamma0 = 5e-3 (§5.4).
    pub gamma0: f64,
    /// I&I estimator gain gamma1 = 1e3 (§5.7).
    pub gamma1: f64,
    /// I&I estimator gain Gamma2 = diag(1.4e-3, 0.26, 0.062) (§5.7, deviation V1; the paper's
    /// scalar 2e-3 is `[2e-3, 2e-3, 2e-3]`).
    pub gamma2: [f64; 3],
    /// CEA estimator gain gamma3 (§5.10; cases 30 / 100 / 500).
    pub gamma3: f64,
    /// CEA estimator gain Gamma4 per channel [roll, pitch, yaw] (§5.10, deviation V9).
    pub gamma4: [f64; 3],
    /// Reference models (zeta 0.9, wn 3 rad/s, §5.5 A9).
    pub reference_filter: SecondOrderFilter,
    /// Virtual-control command filter (zeta 0.8, wn 30 rad/s, §5.5 A10).
    pub virtual_filter: SecondOrderFilter,
    /// Regressor filter (14) (zeta 0.8, wn 30 rad/s, §5.3).
    pub regressor_filter: SecondOrderFilter,
    /// Magnitude/rate-limited actuator command filter (29) (zeta 0.8, wn 30 rad/s, §5.6).
    pub command_filter: SecondOrderFilter,
    /// Initial estimate theta1_hat(0) = [dCX, dCY, dCZ] (MODEL.md §5.7: zero, as in the paper;
    /// non-zero only to check Remark 4, an estimator started at the truth stays there).
    pub theta1_hat0: [f64; 3],
    /// Initial estimate theta2_hat(0) = [dCl, dCm, dCn] (zero by default, see `theta1_hat0`).
    pub theta2_hat0: [f64; 3],
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            scheme: Scheme::Ncea,
            compensate_parameters: true,
            compensate_unsteady: true,
            full_d_dot: true,
            k1: [8.0, 8.0],
            k2: [20.0, 20.0, 20.0],
            a1: [3.0, 3.0],
            a2: [6.0, 6.0, 6.0],
            gamma0: 5e-3,
            gamma1: 1e3,
            gamma2: [1.4e-3, 0.26, 0.062],
            gamma3: 100.0,
            gamma4: [0.007, 1.3, 0.31],
            reference_filter: SecondOrderFilter::REFERENCE,
            virtual_filter: SecondOrderFilter::COMMAND,
            regressor_filter: SecondOrderFilter::COMMAND,
            command_filter: SecondOrderFilter::COMMAND,
            theta1_hat0: [0.0; 3],
            theta2_hat0: [0.0; 3],
        }
    }
}

impl ControllerConfig {
    /// Validate every gain (finite, > 0); `prefix` is the table path in the caller's document.
    pub fn validate(&self, v: &Validator, prefix: &str) -> Result<(), ConfigError> {
        let f = |name: &str| format!("{prefix}.{name}");
        for (i, g) in self.k1.iter().enumerate() {
            v.positive(&f(&format!("k1[{i}]")), *g)?;
        }
        for (i, g) in self.k2.iter().enumerate() {
            v.positive(&f(&format!("k2[{i}]")), *g)?;
        }
        for (i, g) in self.a1.iter().enumerate() {
            v.positive(&f(&format!("a1[{i}]")), *g)?;
        }
        for (i, g) in self.a2.iter().enumerate() {
            v.positive(&f(&format!("a2[{i}]")), *g)?;
        }
        v.positive(&f("gamma0"), self.gamma0)?;
        v.positive(&f("gamma1"), self.gamma1)?;
        for (i, g) in self.gamma2.iter().enumerate() {
            v.positive(&f(&format!("gamma2[{i}]")), *g)?;
        }
        v.positive(&f("gamma3"), self.gamma3)?;
        for (i, g) in self.gamma4.iter().enumerate() {
            v.positive(&f(&format!("gamma4[{i}]")), *g)?;
        }
        self.reference_filter.validate(v, &f("reference_filter"))?;
        self.virtual_filter.validate(v, &f("virtual_filter"))?;
        self.regressor_filter.validate(v, &f("regressor_filter"))?;
        self.command_filter.validate(v, &f("command_filter"))?;
        for i in 0..3 {
            v.in_range(
                &f(&format!("theta1_hat0[{i}]")),
                self.theta1_hat0[i],
                -2.0,
                2.0,
            )?;
            v.in_range(
                &f(&format!("theta2_hat0[{i}]")),
                self.theta2_hat0[i],
                -1.0,
                1.0,
            )?;
        }
        Ok(())
    }
}
