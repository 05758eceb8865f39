//! Divergence detection: a run that leaves the model's domain stops with a typed reason and the
//! time it happened, instead of panicking or producing NaN traces.

use crate::model::plant::{idx, STATE_NAMES};
use serde::{Deserialize, Serialize};

/// Envelope limits outside which the surrogate model is not defined (MODEL.md §4 is built for
/// alpha ∈ [−10°, 90°], |beta| ≤ 30°).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Envelope {
    pub alpha_min_deg: f64,
    pub alpha_max_deg: f64,
    pub beta_max_deg: f64,
    pub vt_min_m_s: f64,
}

impl Default for Envelope {
    fn default() -> Self {
        Self {
            alpha_min_deg: -20.0,
            alpha_max_deg: 95.0,
            beta_max_deg: 45.0,
            vt_min_m_s: 20.0,
        }
    }
}

/// Why a run stopped early.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum DivergenceReason {
    /// A state entry became NaN or infinite.
    NonFinite {
        state: String,
    },
    AlphaOutOfRange {
        alpha_deg: f64,
    },
    BetaOutOfRange {
        beta_deg: f64,
    },
    AirspeedTooLow {
        vt_m_s: f64,
    },
    GroundContact {
        h_m: f64,
    },
}

impl std::fmt::Display for DivergenceReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NonFinite { state } => write!(f, "non-finite state `{state}`"),
            Self::AlphaOutOfRange { alpha_deg } => {
                write!(f, "alpha {alpha_deg:.2} deg out of range")
            }
            Self::BetaOutOfRange { beta_deg } => write!(f, "|beta| {beta_deg:.2} deg out of range"),
            Self::AirspeedTooLow { vt_m_s } => write!(f, "airspeed {vt_m_s:.2} m/s too low"),
            Self::GroundContact { h_m } => write!(f, "ground contact (h = {h_m:.1} m)"),
        }
    }
}

/// A divergence with the simulation time at which it was detected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Divergence {
    pub reason: DivergenceReason,
    pub t_s: f64,
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "diverged at t = {:.3} s: {}", self.t_s, self.reason)
    }
}

impl Envelope {
    /// Check a full state vector whose first 25 entries are the plant state. A non-finite entry
    /// is reported by its name in `names` (the system's state names), by index if unnamed.
    pub fn check(&self, x: &[f64], names: &[&str]) -> Option<DivergenceReason> {
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            let state = names
                .get(i)
                .or_else(|| STATE_NAMES.get(i))
                .map_or_else(|| format!("x[{i}]"), |s| (*s).to_string());
            return Some(DivergenceReason::NonFinite { state });
        }
        let alpha_deg = x[idx::ALPHA].to_degrees();
        if alpha_deg < self.alpha_min_deg || alpha_deg > self.alpha_max_deg {
            return Some(DivergenceReason::AlphaOutOfRange { alpha_deg });
        }
        let beta_deg = x[idx::BETA].to_degrees();
        if beta_deg.abs() > self.beta_max_deg {
            return Some(DivergenceReason::BetaOutOfRange { beta_deg });
        }
        if x[idx::VT] < self.vt_min_m_s {
            return Some(DivergenceReason::AirspeedTooLow { vt_m_s: x[idx::VT] });
        }
        if x[idx::H] <= 0.0 {
            return Some(DivergenceReason::GroundContact { h_m: x[idx::H] });
        }
        None
    }
}
