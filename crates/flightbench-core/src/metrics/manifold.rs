//! Manifold convergence times of MODEL.md §9.
//!
//! For each residual (`r_W1 = ||W1 eta_tilde||`, `r_W2 = ||W2 eta_tilde||`,
//! `r_D1 = ||D1 theta1_tilde||`, `r_D2 = ||D2 theta2_tilde||`) the convergence time is the time of
//! the first sample from which on `r < threshold` at every remaining sample: `t_{j+1}` for the
//! last sample j with `r_j ≥ threshold`, 0 if `r < threshold` throughout, and "never" (`None`)
//! if `r ≥ threshold` at the final sample. The manifold time is the maximum of the four
//! ("never" if any is never).

use std::f64::consts::PI;

/// Threshold of `r_W1` and `r_D1`: 0.1 deg/s in rad/s (1.745e-3).
pub const SIGMA_RESIDUAL_THRESHOLD_RAD_S: f64 = 0.1 * PI / 180.0;
/// Threshold of `r_W2` and `r_D2`: 0.5 deg/s² in rad/s² (8.73e-3).
pub const RATE_RESIDUAL_THRESHOLD_RAD_S2: f64 = 0.5 * PI / 180.0;

/// Streaming convergence-time tracker of one residual (O(1) memory).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConvergenceTracker {
    threshold: f64,
    /// Whether the latest sample was at or above the threshold.
    above_at_latest: bool,
    /// Candidate convergence time: the sample after the latest one at or above the threshold.
    since_s: f64,
}

impl ConvergenceTracker {
    /// A tracker with the given threshold (same unit as the residual).
    pub const fn new(threshold: f64) -> Self {
        Self {
            threshold,
            above_at_latest: false,
            since_s: 0.0,
        }
    }

    /// Add the residual `r` of the sample at time `t` \[s\]. A NaN residual counts as above.
    #[inline]
    pub fn push(&mut self, t: f64, r: f64) {
        if self.above_at_latest {
            self.since_s = t;
        }
        self.above_at_latest = r.is_nan() || r >= self.threshold;
    }

    /// The convergence time so far: `None` if the latest residual is at or above the threshold.
    pub fn time_s(&self) -> Option<f64> {
        if self.above_at_latest {
            None
        } else {
            Some(self.since_s)
        }
    }
}

/// Manifold time: the maximum of the four convergence times, `None` if any is `None`.
pub fn manifold_time(times: [Option<f64>; 4]) -> Option<f64> {
    times
        .into_iter()
        .try_fold(0.0f64, |acc, t| t.map(|t| acc.max(t)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threshold_values() {
        assert!((SIGMA_RESIDUAL_THRESHOLD_RAD_S - 1.745329e-3).abs() < 1e-9);
        assert!((RATE_RESIDUAL_THRESHOLD_RAD_S2 - 8.726646e-3).abs() < 1e-9);
    }

    #[test]
    fn equal_to_threshold_counts_as_not_converged() {
        let mut c = ConvergenceTracker::new(1.0);
        c.push(0.0, 1.0);
        assert_eq!(c.time_s(), None);
        c.push(0.5, 0.999);
        assert_eq!(c.time_s(), Some(0.5));
    }

    #[test]
    fn manifold_time_is_max_or_never() {
        assert_eq!(
            manifold_time([Some(1.0), Some(3.0), Some(0.0), Some(2.0)]),
            Some(3.0)
        );
        assert_eq!(manifold_time([Some(1.0), None, Some(0.0), Some(2.0)]), None);
        assert_eq!(manifold_time([Some(0.0); 4]), Some(0.0));
    }
}
