//! The true aircraft's deviation from the airframe the controller models (Monte Carlo
//! dispersions of mass properties, CG position and actuators).
//!
//! A scenario flies one [`Airframe`]; the controller's nominal model (regressors, G2, the command
//! filter (29) of MODEL.md §5.6) is built from it. An [`AirframeVariation`] changes only the
//! *plant's* copy, so every non-nominal value is a model error the controller does not know —
//! the same role the true uncertainty offsets theta1, theta2 play for the aerodynamics (§4.3).
//!
//! Physics of each factor:
//! * `mass_scale`, `ix_scale`, `iy_scale`, `iz_scale` multiply m, Ix, Iy, Iz; Ixz is kept. The
//!   inertia parameters c1..c9 of MODEL.md §2.3 are recomputed from the scaled tensor (and must
//!   keep `Gamma = Ix Iz − Ixz² > 0`).
//! * `cg_x_offset_m` moves the centre of gravity forward along body x (negative: aft). The
//!   nozzle exits sit `xT` behind the CG (§2.3: `r_k = [−xT, y_k, 0]`), so the thrust-vectoring
//!   pitch and yaw moment arm becomes `xT + cg_x_offset_m`. The surrogate aerodynamic moment
//!   coefficients (§4) are taken about the actual CG, i.e. the aerodynamic moment reference
//!   travels with the CG; the offset therefore acts on the thrust-vectoring moments (`M_T`, `N_T`
//!   of §2.3 and the TV columns of G2), which dominate above the 50–55° surface blend-out of the
//!   Herbst manoeuvre (§8.2). A table airframe's coefficients are about the data's reference
//!   centre (§4.6), so there the offset also moves the CG in the build-up's transfer terms:
//!   `x_cg_frac` becomes `x_cg_frac − cg_x_offset_m / c̄` (forward is a smaller fraction).
//! * `bandwidth_scale.<act>` and `rate_limit_scale.<act>` multiply the actuator bandwidth `w_a`
//!   and rate limit `R` of Table 1 (§1). The magnitude limits are not varied: they are mechanical
//!   stops the command filter (29) is designed around.

use super::aerodynamics::AeroModel;
use super::airframe::{Airframe, N_ACT};
use crate::config::{ConfigError, Validator};
use crate::registry::PerActuator;
use serde::{Deserialize, Serialize};

/// One factor per actuator: the registry's [`PerActuator`], 1 for every actuator a TOML table
/// does not name (an unknown name is refused, naming it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "PerActuator<Option<f64>>", into = "PerActuator<f64>")]
pub struct ActuatorScales(pub PerActuator<f64>);

impl Default for ActuatorScales {
    fn default() -> Self {
        Self(PerActuator::from_array([1.0; N_ACT]))
    }
}

impl From<PerActuator<Option<f64>>> for ActuatorScales {
    fn from(named: PerActuator<Option<f64>>) -> Self {
        Self(named.map(|v| v.unwrap_or(1.0)))
    }
}

impl From<ActuatorScales> for PerActuator<f64> {
    fn from(s: ActuatorScales) -> Self {
        s.0
    }
}

impl std::ops::Deref for ActuatorScales {
    type Target = PerActuator<f64>;
    fn deref(&self) -> &PerActuator<f64> {
        &self.0
    }
}

impl std::ops::DerefMut for ActuatorScales {
    fn deref_mut(&mut self) -> &mut PerActuator<f64> {
        &mut self.0
    }
}

/// Deviation of the true aircraft from the nominal airframe (default: none).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AirframeVariation {
    /// Multiplies the mass m.
    pub mass_scale: f64,
    /// Multiply the principal moments of inertia Ix, Iy, Iz.
    pub ix_scale: f64,
    pub iy_scale: f64,
    pub iz_scale: f64,
    /// CG shift forward along body x \[m\]; the nozzle moment arm becomes xT + offset.
    pub cg_x_offset_m: f64,
    /// Multiplies each actuator bandwidth w_a.
    pub bandwidth_scale: ActuatorScales,
    /// Multiplies each actuator rate limit R.
    pub rate_limit_scale: ActuatorScales,
}

impl Default for AirframeVariation {
    fn default() -> Self {
        Self {
            mass_scale: 1.0,
            ix_scale: 1.0,
            iy_scale: 1.0,
            iz_scale: 1.0,
            cg_x_offset_m: 0.0,
            bandwidth_scale: ActuatorScales::default(),
            rate_limit_scale: ActuatorScales::default(),
        }
    }
}

impl AirframeVariation {
    /// `true` when this is the nominal aircraft.
    pub fn is_nominal(&self) -> bool {
        *self == Self::default()
    }

    /// Range checks, naming `prefix.field`: scales in [0.2, 5], |CG offset| ≤ 2 m.
    pub fn validate(&self, v: &Validator<'_>, prefix: &str) -> Result<(), ConfigError> {
        for (name, val) in [
            ("mass_scale", self.mass_scale),
            ("ix_scale", self.ix_scale),
            ("iy_scale", self.iy_scale),
            ("iz_scale", self.iz_scale),
        ] {
            v.in_range(&format!("{prefix}.{name}"), val, 0.2, 5.0)?;
        }
        v.in_range(
            &format!("{prefix}.cg_x_offset_m"),
            self.cg_x_offset_m,
            -2.0,
            2.0,
        )?;
        for (table, scales) in [
            ("bandwidth_scale", &self.bandwidth_scale),
            ("rate_limit_scale", &self.rate_limit_scale),
        ] {
            for (name, val) in super::ACTUATOR_NAMES.iter().zip(scales.to_array()) {
                v.in_range(&format!("{prefix}.{table}.{name}"), val, 0.2, 5.0)?;
            }
        }
        Ok(())
    }

    /// The true airframe: `nominal` with this variation applied, re-validated (so c1..c9 follow
    /// the scaled inertias). `file` names the scenario in errors.
    pub fn apply(&self, file: &str, nominal: &Airframe) -> Result<Airframe, ConfigError> {
        if self.is_nominal() {
            return Ok(nominal.clone());
        }
        let mut spec = nominal.spec.clone();
        spec.mass.mass_kg *= self.mass_scale;
        spec.mass.ix_kg_m2 *= self.ix_scale;
        spec.mass.iy_kg_m2 *= self.iy_scale;
        spec.mass.iz_kg_m2 *= self.iz_scale;
        spec.geometry.nozzle_x_m += self.cg_x_offset_m;
        let bw = self.bandwidth_scale.to_array();
        let rl = self.rate_limit_scale.to_array();
        let a = &mut spec.actuators;
        for (i, act) in [
            &mut a.da, &mut a.de, &mut a.dr, &mut a.dyl, &mut a.dyr, &mut a.dzl, &mut a.dzr,
        ]
        .into_iter()
        .enumerate()
        {
            act.bandwidth_rad_s *= bw[i];
            act.rate_limit_deg_s *= rl[i];
        }
        // The aerodynamic model is the nominal's (tables are shared, not re-read); for tables
        // the CG shift also moves the moment reference transfer dx = x_cg_ref − x_cg (§4.6).
        let mut aero = nominal.aero.clone();
        if let AeroModel::Tables(t) = &mut aero {
            t.x_cg_frac -= self.cg_x_offset_m / nominal.cbar;
        }
        Airframe::with_aero(&format!("{file} (plant variation)"), spec, aero)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize, Serialize, PartialEq)]
    struct Wrapper {
        scales: ActuatorScales,
    }

    #[test]
    fn actuator_scales_name_some_actuators_default_the_rest_and_refuse_unknown_names() {
        let w: Wrapper = toml::from_str("[scales]\nde = 0.5\ndzr = 2.0\n").unwrap();
        assert_eq!(w.scales.to_array(), [1.0, 0.5, 1.0, 1.0, 1.0, 1.0, 2.0]);
        // The same shape back: a table of the seven actuators by name, in state order.
        let text = toml::to_string(&w).unwrap();
        assert_eq!(
            text,
            "[scales]\nda = 1.0\nde = 0.5\ndr = 1.0\ndyl = 1.0\ndyr = 1.0\ndzl = 1.0\ndzr = 2.0\n"
        );
        assert_eq!(toml::from_str::<Wrapper>(&text).unwrap(), w);
        let e = toml::from_str::<Wrapper>("[scales]\ndx = 0.5\n").unwrap_err();
        assert!(e.to_string().contains("unknown field `dx`"), "{e}");
        let mut s = ActuatorScales::default();
        *s.get_mut(3).unwrap() = 0.7;
        assert_eq!(s.dyl, 0.7);
        assert!(s.get_mut(7).is_none());
    }
}
