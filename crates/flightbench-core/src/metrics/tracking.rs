//! Tracking-error metrics of MODEL.md §9: RMSE (55) over alpha, beta \[deg\] and ps \[deg/s\], per
//! channel, and the maximum instantaneous combined error (choice A16).

/// Streaming sums for the tracking metrics (O(1) memory).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrackingAccumulator {
    samples: u64,
    /// Sums of squared errors of alpha [deg²], beta [deg²], ps [(deg/s)²].
    sum_sq: [f64; 3],
    max_error_deg: f64,
    max_alpha_error_deg: f64,
}

/// The tracking part of the report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingSummary {
    pub rmse_deg: f64,
    pub rmse_alpha_deg: f64,
    pub rmse_beta_deg: f64,
    pub rmse_ps_deg_s: f64,
    pub max_error_deg: f64,
    pub max_alpha_error_deg: f64,
}

impl TrackingAccumulator {
    /// Add one sample's errors `[alpha − alpha_r, beta − beta_r, ps − ps_r]` in rad, rad, rad/s.
    #[inline]
    pub fn push(&mut self, error_si: [f64; 3]) {
        let e = error_si.map(f64::to_degrees);
        let sq = e.map(|x| x * x);
        for (s, q) in self.sum_sq.iter_mut().zip(sq) {
            *s += q;
        }
        self.samples += 1;
        self.max_error_deg = self.max_error_deg.max((sq[0] + sq[1] + sq[2]).sqrt());
        self.max_alpha_error_deg = self.max_alpha_error_deg.max(e[0].abs());
    }

    /// RMSE (55) `sqrt((1/n) Σ (e_alpha² + e_beta² + e_ps²))`, per-channel RMSE, and the maxima.
    /// All zero without samples.
    pub fn summary(&self) -> TrackingSummary {
        let n = self.samples.max(1) as f64;
        let [a, b, p] = self.sum_sq;
        TrackingSummary {
            rmse_deg: ((a + b + p) / n).sqrt(),
            rmse_alpha_deg: (a / n).sqrt(),
            rmse_beta_deg: (b / n).sqrt(),
            rmse_ps_deg_s: (p / n).sqrt(),
            max_error_deg: self.max_error_deg,
            max_alpha_error_deg: self.max_alpha_error_deg,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn combined_rmse_is_root_sum_of_channel_squares() {
        let mut acc = TrackingAccumulator::default();
        let d = 1f64.to_radians();
        acc.push([3.0 * d, 0.0, 0.0]);
        acc.push([0.0, 4.0 * d, 0.0]);
        let s = acc.summary();
        assert!((s.rmse_deg - (25.0f64 / 2.0).sqrt()).abs() < 1e-12);
        assert!(
            (s.rmse_deg.powi(2) - s.rmse_alpha_deg.powi(2) - s.rmse_beta_deg.powi(2)).abs() < 1e-12
        );
        assert!((s.max_error_deg - 4.0).abs() < 1e-12);
        assert!((s.max_alpha_error_deg - 3.0).abs() < 1e-12);
    }
}
