//! Actuator saturation statistics of MODEL.md §9, per actuator, on the actual positions delta.
//!
//! A sample is at the magnitude limit when `|delta| ≥ 0.98 M`, at the rate limit when
//! `|delta_dot| ≥ 0.98 R` (delta_dot = the actuator rate `S_R(w_a (S_M(u_c) − delta))` at t_k,
//! not a finite difference). An episode is a maximal run of consecutive samples at either limit;
//! its length is its number of samples × h.

use serde::{Deserialize, Serialize};

/// Fraction of a limit at which an actuator counts as saturated (§9).
pub const SATURATION_FRACTION: f64 = 0.98;

/// One value per actuator (the registry's per-actuator shape).
pub use crate::registry::PerActuator;

/// Saturation statistics of one actuator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSaturation {
    /// Samples with `|delta| ≥ 0.98 M` / all samples.
    pub mag_sat_fraction: f64,
    /// Samples with `|delta_dot| ≥ 0.98 R` / all samples.
    pub rate_sat_fraction: f64,
    /// Maximal runs of consecutive samples at either limit.
    pub sat_episodes: u64,
    /// Longest episode: its number of samples × h \[s\].
    pub longest_sat_s: f64,
    /// `max |delta − u_d|` \[deg\].
    pub max_cmd_gap_deg: f64,
}

/// Streaming saturation statistics of one actuator (O(1) memory).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SaturationTracker {
    mag_limit: f64,
    rate_limit: f64,
    mag_samples: u64,
    rate_samples: u64,
    episodes: u64,
    current_run: u64,
    longest_run: u64,
    max_gap_rad: f64,
}

impl SaturationTracker {
    /// A tracker for an actuator with magnitude limit M \[rad\] and rate limit R \[rad/s\].
    pub const fn new(mag_limit_rad: f64, rate_limit_rad_s: f64) -> Self {
        Self {
            mag_limit: mag_limit_rad,
            rate_limit: rate_limit_rad_s,
            mag_samples: 0,
            rate_samples: 0,
            episodes: 0,
            current_run: 0,
            longest_run: 0,
            max_gap_rad: 0.0,
        }
    }

    /// Add one sample: position delta \[rad\], rate delta_dot \[rad/s\], nominal command u_d \[rad\].
    #[inline]
    pub fn push(&mut self, delta: f64, delta_dot: f64, u_d: f64) {
        let at_mag = delta.abs() >= SATURATION_FRACTION * self.mag_limit;
        let at_rate = delta_dot.abs() >= SATURATION_FRACTION * self.rate_limit;
        self.mag_samples += u64::from(at_mag);
        self.rate_samples += u64::from(at_rate);
        if at_mag || at_rate {
            if self.current_run == 0 {
                self.episodes += 1;
            }
            self.current_run += 1;
            self.longest_run = self.longest_run.max(self.current_run);
        } else {
            self.current_run = 0;
        }
        self.max_gap_rad = self.max_gap_rad.max((delta - u_d).abs());
    }

    /// The statistics over `samples` samples of step `step_h_s`.
    pub fn summary(&self, samples: u64, step_h_s: f64) -> ActuatorSaturation {
        let n = samples.max(1) as f64;
        ActuatorSaturation {
            mag_sat_fraction: self.mag_samples as f64 / n,
            rate_sat_fraction: self.rate_samples as f64 / n,
            sat_episodes: self.episodes,
            longest_sat_s: self.longest_run as f64 * step_h_s,
            max_cmd_gap_deg: self.max_gap_rad.to_degrees(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn episode_spans_magnitude_and_rate_saturation() {
        let mut s = SaturationTracker::new(1.0, 10.0);
        // rate-limited, then magnitude-limited, then free: one episode of 2 samples.
        s.push(0.5, 9.9, 0.5);
        s.push(0.99, 0.0, 2.0);
        s.push(0.5, 0.0, 0.5);
        let r = s.summary(3, 0.5);
        assert_eq!(r.sat_episodes, 1);
        assert_eq!(r.longest_sat_s, 1.0);
        assert!((r.mag_sat_fraction - 1.0 / 3.0).abs() < 1e-15);
        assert!((r.rate_sat_fraction - 1.0 / 3.0).abs() < 1e-15);
        assert!((r.max_cmd_gap_deg - 1.01f64.to_degrees()).abs() < 1e-12);
    }

    #[test]
    fn per_actuator_lookup_by_name() {
        let p = PerActuator::from_array([0, 1, 2, 3, 4, 5, 6]);
        assert_eq!(p.get("dyr"), Some(&4));
        assert_eq!(p.get("dx"), None);
        assert_eq!(p.entries()[6], ("dzr", &6));
    }
}
