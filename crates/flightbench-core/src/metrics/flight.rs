//! Flight-envelope quantities of MODEL.md §9: track change (unwrapped chi), max alpha,
//! min/max Vt, max Qbar.

use std::f64::consts::TAU;

/// Wrap an angle difference into `[−pi, pi]`.
#[inline]
pub fn wrap_pi(d: f64) -> f64 {
    d - TAU * (d / TAU).round()
}

/// Streaming unwrap of the track angle chi (O(1) memory): the sum of the wrapped differences
/// between consecutive samples, i.e. `unwrap(chi)(t_k) − chi(0)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrackUnwrap {
    previous_rad: Option<f64>,
    change_rad: f64,
}

impl TrackUnwrap {
    /// Add the track angle `chi = atan2(e_dot, n_dot)` \[rad\] of the next sample.
    #[inline]
    pub fn push(&mut self, chi_rad: f64) {
        if let Some(p) = self.previous_rad {
            self.change_rad += wrap_pi(chi_rad - p);
        }
        self.previous_rad = Some(chi_rad);
    }

    /// `unwrap(chi)(t_latest) − chi(0)` \[rad\].
    pub fn change_rad(&self) -> f64 {
        self.change_rad
    }
}

/// Running extremes of the envelope quantities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvelopeExtremes {
    pub max_alpha_rad: f64,
    pub min_vt_m_s: f64,
    pub max_vt_m_s: f64,
    pub max_qbar_pa: f64,
}

impl Default for EnvelopeExtremes {
    fn default() -> Self {
        Self {
            max_alpha_rad: f64::NEG_INFINITY,
            min_vt_m_s: f64::INFINITY,
            max_vt_m_s: f64::NEG_INFINITY,
            max_qbar_pa: f64::NEG_INFINITY,
        }
    }
}

impl EnvelopeExtremes {
    /// Add one sample.
    #[inline]
    pub fn push(&mut self, alpha_rad: f64, vt_m_s: f64, qbar_pa: f64) {
        self.max_alpha_rad = self.max_alpha_rad.max(alpha_rad);
        self.min_vt_m_s = self.min_vt_m_s.min(vt_m_s);
        self.max_vt_m_s = self.max_vt_m_s.max(vt_m_s);
        self.max_qbar_pa = self.max_qbar_pa.max(qbar_pa);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn unwrap_across_the_pi_cut() {
        let mut u = TrackUnwrap::default();
        // 170° → −170° is +20°, not −340°.
        for chi in [170f64, 179.0, -179.0, -170.0] {
            u.push(chi.to_radians());
        }
        assert!((u.change_rad().to_degrees() - 20.0).abs() < 1e-12);
        assert!((wrap_pi(2.5 * PI) - 0.5 * PI).abs() < 1e-12);
        assert!((wrap_pi(-1.5 * PI) - 0.5 * PI).abs() < 1e-12);
        assert!(wrap_pi(PI).abs() <= PI);
    }
}
