//! Airframe constants (MODEL.md §3.1 and Table 1 of §1) as a validated serde document.
//!
//! The built-in airframe is the F-16/MATV-class surrogate of MODEL.md §3.1, embedded in the binary
//! as TOML (`flightbench show airframe` prints it). A user may load another document with the
//! same fields; it is validated on load and every error names the file, the field and the value.
//! [`AirframeSpec`] is the document as written (degrees, readable names); [`Airframe`] is the
//! validated, derived form the dynamics use (radians, inertia parameters c1..c9).

use crate::config::{self, ConfigError, Validator};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The built-in airframe document.
pub const BUILTIN_AIRFRAME_TOML: &str = include_str!("data/f16_matv.toml");
/// Name under which the built-in airframe is reported in errors and provenance.
pub const BUILTIN_AIRFRAME_NAME: &str = "<built-in airframe f16_matv.toml>";

/// Number of actuators (Table 1): da, de, dr, dyl, dyr, dzl, dzr.
pub const N_ACT: usize = 7;
/// Actuator names in state-vector order.
pub const ACTUATOR_NAMES: [&str; N_ACT] = ["da", "de", "dr", "dyl", "dyr", "dzl", "dzr"];

/// Mass properties (body axes, Ixz the only product of inertia).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MassSpec {
    pub mass_kg: f64,
    pub ix_kg_m2: f64,
    pub iy_kg_m2: f64,
    pub iz_kg_m2: f64,
    pub ixz_kg_m2: f64,
}

/// Reference geometry and nozzle positions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometrySpec {
    pub wing_area_m2: f64,
    pub span_m: f64,
    pub chord_m: f64,
    /// Distance of the nozzle exit points behind the CG (xT).
    pub nozzle_x_m: f64,
    /// Lateral spacing of the two nozzles (yT); each sits at ±yT/2.
    pub nozzle_spacing_m: f64,
}

/// Thrust range per engine.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PropulsionSpec {
    pub thrust_min_n: f64,
    pub thrust_max_n: f64,
}

/// One actuator of Table 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSpec {
    pub bandwidth_rad_s: f64,
    pub mag_limit_deg: f64,
    pub rate_limit_deg_s: f64,
}

/// The seven actuators by name.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorsSpec {
    pub da: ActuatorSpec,
    pub de: ActuatorSpec,
    pub dr: ActuatorSpec,
    pub dyl: ActuatorSpec,
    pub dyr: ActuatorSpec,
    pub dzl: ActuatorSpec,
    pub dzr: ActuatorSpec,
}

impl ActuatorsSpec {
    /// The actuators in state-vector order, with their names.
    pub fn in_order(&self) -> [(&'static str, &ActuatorSpec); N_ACT] {
        [
            ("da", &self.da),
            ("de", &self.de),
            ("dr", &self.dr),
            ("dyl", &self.dyl),
            ("dyr", &self.dyr),
            ("dzl", &self.dzl),
            ("dzr", &self.dzr),
        ]
    }
}

/// The airframe document as written in TOML.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AirframeSpec {
    pub name: String,
    pub mass: MassSpec,
    pub geometry: GeometrySpec,
    pub propulsion: PropulsionSpec,
    pub actuators: ActuatorsSpec,
}

/// Inertia parameters of MODEL.md §2.3 (Stevens & Lewis, Ixz only).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct InertiaParams {
    pub gamma: f64,
    pub c1: f64,
    pub c2: f64,
    pub c3: f64,
    pub c4: f64,
    pub c5: f64,
    pub c6: f64,
    pub c7: f64,
    pub c8: f64,
    pub c9: f64,
}

impl InertiaParams {
    /// MODEL.md §2.3: `Gamma = Ix Iz − Ixz²`, `c1 = ((Iy − Iz) Iz − Ixz²)/Gamma`, …, `c9 = Ix/Gamma`.
    pub fn from_inertia(ix: f64, iy: f64, iz: f64, ixz: f64) -> Self {
        let gamma = ix * iz - ixz * ixz;
        Self {
            gamma,
            c1: ((iy - iz) * iz - ixz * ixz) / gamma,
            c2: (ix - iy + iz) * ixz / gamma,
            c3: iz / gamma,
            c4: ixz / gamma,
            c5: (iz - ix) / iy,
            c6: ixz / iy,
            c7: 1.0 / iy,
            c8: (ix * (ix - iy) + ixz * ixz) / gamma,
            c9: ix / gamma,
        }
    }
}

/// Validated, derived airframe constants in SI units (radians) as used by the dynamics.
#[derive(Debug, Clone, PartialEq)]
pub struct Airframe {
    pub name: String,
    pub mass_kg: f64,
    pub ix: f64,
    pub iy: f64,
    pub iz: f64,
    pub ixz: f64,
    pub inertia: InertiaParams,
    /// Wing area S [m²].
    pub s: f64,
    /// Span b [m].
    pub b: f64,
    /// Mean aerodynamic chord cbar [m].
    pub cbar: f64,
    /// Nozzle exit distance behind the CG, xT [m].
    pub x_t: f64,
    /// Lateral nozzle spacing yT [m].
    pub y_t: f64,
    pub thrust_min_n: f64,
    pub thrust_max_n: f64,
    /// Actuator bandwidths w_a [rad/s].
    pub act_bandwidth: [f64; N_ACT],
    /// Actuator magnitude limits M [rad].
    pub act_mag_limit: [f64; N_ACT],
    /// Actuator rate limits R [rad/s].
    pub act_rate_limit: [f64; N_ACT],
    /// The document this airframe was built from.
    pub spec: AirframeSpec,
}

impl Airframe {
    /// The built-in F-16/MATV-class surrogate (MODEL.md §3.1).
    pub fn builtin() -> Self {
        // The embedded document is validated by a unit test; failing here would be a build defect.
        match Self::from_toml_str(BUILTIN_AIRFRAME_NAME, BUILTIN_AIRFRAME_TOML) {
            Ok(a) => a,
            Err(e) => unreachable!("built-in airframe is invalid: {e}"),
        }
    }

    /// Parse and validate an airframe document; `file` names it in errors.
    pub fn from_toml_str(file: &str, text: &str) -> Result<Self, ConfigError> {
        let spec: AirframeSpec = config::parse_toml(file, text)?;
        Self::from_spec(file, spec)
    }

    /// Load and validate an airframe file.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let (spec, _text): (AirframeSpec, String) = config::load_toml(path)?;
        Self::from_spec(&path.display().to_string(), spec)
    }

    /// Validate a parsed document: every number finite, mass and inertias positive, Gamma > 0,
    /// geometry positive, thrust range ordered, actuator limits positive.
    pub fn from_spec(file: &str, spec: AirframeSpec) -> Result<Self, ConfigError> {
        let v = Validator::new(file);
        let m = &spec.mass;
        v.positive("mass.mass_kg", m.mass_kg)?;
        v.positive("mass.ix_kg_m2", m.ix_kg_m2)?;
        v.positive("mass.iy_kg_m2", m.iy_kg_m2)?;
        v.positive("mass.iz_kg_m2", m.iz_kg_m2)?;
        v.finite("mass.ixz_kg_m2", m.ixz_kg_m2)?;
        let inertia = InertiaParams::from_inertia(m.ix_kg_m2, m.iy_kg_m2, m.iz_kg_m2, m.ixz_kg_m2);
        if inertia.gamma.is_nan() || inertia.gamma <= 0.0 {
            return Err(v.error(
                "mass.ixz_kg_m2",
                m.ixz_kg_m2,
                &format!(
                    "Gamma = Ix Iz - Ixz^2 = {:.6e} must be > 0 (inertia tensor not positive definite)",
                    inertia.gamma
                ),
            ));
        }
        let g = &spec.geometry;
        v.positive("geometry.wing_area_m2", g.wing_area_m2)?;
        v.positive("geometry.span_m", g.span_m)?;
        v.positive("geometry.chord_m", g.chord_m)?;
        v.positive("geometry.nozzle_x_m", g.nozzle_x_m)?;
        v.positive("geometry.nozzle_spacing_m", g.nozzle_spacing_m)?;
        let p = &spec.propulsion;
        v.positive("propulsion.thrust_min_n", p.thrust_min_n)?;
        v.positive("propulsion.thrust_max_n", p.thrust_max_n)?;
        if p.thrust_max_n <= p.thrust_min_n {
            return Err(v.error(
                "propulsion.thrust_max_n",
                p.thrust_max_n,
                &format!("must be > propulsion.thrust_min_n = {}", p.thrust_min_n),
            ));
        }
        let mut bw = [0.0; N_ACT];
        let mut mag = [0.0; N_ACT];
        let mut rate = [0.0; N_ACT];
        for (i, (name, a)) in spec.actuators.in_order().into_iter().enumerate() {
            bw[i] = v.positive(
                &format!("actuators.{name}.bandwidth_rad_s"),
                a.bandwidth_rad_s,
            )?;
            let mfield = format!("actuators.{name}.mag_limit_deg");
            mag[i] = v
                .in_range(&mfield, a.mag_limit_deg, 0.0, 90.0)?
                .to_radians();
            if mag[i] == 0.0 {
                return Err(v.error(&mfield, a.mag_limit_deg, "must be > 0"));
            }
            rate[i] = v
                .positive(
                    &format!("actuators.{name}.rate_limit_deg_s"),
                    a.rate_limit_deg_s,
                )?
                .to_radians();
        }
        Ok(Self {
            name: spec.name.clone(),
            mass_kg: m.mass_kg,
            ix: m.ix_kg_m2,
            iy: m.iy_kg_m2,
            iz: m.iz_kg_m2,
            ixz: m.ixz_kg_m2,
            inertia,
            s: g.wing_area_m2,
            b: g.span_m,
            cbar: g.chord_m,
            x_t: g.nozzle_x_m,
            y_t: g.nozzle_spacing_m,
            thrust_min_n: p.thrust_min_n,
            thrust_max_n: p.thrust_max_n,
            act_bandwidth: bw,
            act_mag_limit: mag,
            act_rate_limit: rate,
            spec,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_parses_and_validates() {
        let a = Airframe::from_toml_str(BUILTIN_AIRFRAME_NAME, BUILTIN_AIRFRAME_TOML).unwrap();
        assert_eq!(a.mass_kg, 9295.44);
        assert!((a.act_mag_limit[2] - 25f64.to_radians()).abs() < 1e-15);
    }
}
