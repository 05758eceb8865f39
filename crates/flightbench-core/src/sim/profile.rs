//! Command profiles (MODEL.md §8): smooth ramps, knot profiles, raised-cosine bumps.
//!
//! Scenario documents describe every command (alpha_d, beta_d, ps_d, thrust) as a [`Profile`]:
//! plain serde data, internally tagged by `kind`, e.g.
//!
//! ```toml
//! alpha_deg = { kind = "knots", knots = [[0, 7.5], [3, 7.5], [6, 20]] }
//! ps_dps    = { kind = "bump", t0_s = 6, duration_s = 4, peak = 45 }
//! beta_deg  = { kind = "constant", value = 0 }
//! ```
//!
//! A profile is unit-agnostic: the field that holds it says the unit (`alpha_deg`, `thrust_n`).
//! Every shape has an analytic time derivative ([`Profile::derivative`]) and analytic bounds on
//! its value, rate and acceleration, so a scenario validator can check commands against the
//! envelope without sampling. Profiles are evaluated at the RK4 stage time (MODEL.md §7).

use crate::config::{ConfigError, Validator};
use crate::model::aero::{smoothstep, smoothstep_deriv};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A command profile `y(t)` (MODEL.md §8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Profile {
    /// `y(t) = value`.
    Constant { value: f64 },
    /// `y(t) = before` for `t < t_s`, `after` for `t ≥ t_s` (MODEL.md §7: a step "at t_s" takes
    /// its new value for `t ≥ t_s`).
    Step { t_s: f64, before: f64, after: f64 },
    /// `RAMP(t; t0, t1, from, to) = from + (to − from) SS(t; t0, t1)` (§8), C1.
    Ramp {
        t0_s: f64,
        t1_s: f64,
        from: f64,
        to: f64,
    },
    /// `KNOTS(t; (t0, y0), …, (tn, yn))` (§8): `y0` for `t < t0`, RAMP between consecutive knots,
    /// `yn` for `t ≥ tn`. Each knot is `[time_s, value]`; consecutive equal values are a hold.
    Knots { knots: Vec<[f64; 2]> },
    /// Raised-cosine bump `peak (1 − cos(2 pi (t − t0)/duration))/2` on `[t0, t0 + duration]`,
    /// zero elsewhere (§8.2); C1, integral `peak · duration / 2`.
    Bump {
        t0_s: f64,
        duration_s: f64,
        peak: f64,
    },
    /// The sum of the terms (e.g. a knot profile plus a bump).
    Sum { terms: Vec<Profile> },
}

/// A time interval `[start_s, end_s]` over which a profile changes smoothly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    pub start_s: f64,
    pub end_s: f64,
}

/// A step that occurs strictly inside a smooth transition of the same profile
/// (see [`Profile::step_during_transition`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepDuringTransition {
    pub step_s: f64,
    pub transition: Transition,
}

/// `RAMP(t; t0, t1, y0, y1) = y0 + (y1 − y0) SS(t; t0, t1)` (MODEL.md §8).
#[inline]
pub fn ramp(t: f64, t0: f64, t1: f64, y0: f64, y1: f64) -> f64 {
    y0 + (y1 - y0) * smoothstep(t, t0, t1)
}

/// Time derivative of [`ramp`]: `(y1 − y0) SS'(t; t0, t1)`.
#[inline]
pub(crate) fn ramp_rate(t: f64, t0: f64, t1: f64, y0: f64, y1: f64) -> f64 {
    (y1 - y0) * smoothstep_deriv(t, t0, t1)
}

/// Raised-cosine bump `peak (1 − cos(2 pi (t − t0)/duration))/2` on `[t0, t0 + duration]`, else 0.
#[inline]
pub fn bump(t: f64, t0: f64, duration: f64, peak: f64) -> f64 {
    let x = (t - t0) / duration;
    if (0.0..=1.0).contains(&x) {
        0.5 * peak * (1.0 - (2.0 * PI * x).cos())
    } else {
        0.0
    }
}

/// Time derivative of [`bump`]: `peak (pi/duration) sin(2 pi (t − t0)/duration)` inside, else 0.
#[inline]
pub(crate) fn bump_rate(t: f64, t0: f64, duration: f64, peak: f64) -> f64 {
    let x = (t - t0) / duration;
    if (0.0..=1.0).contains(&x) {
        peak * PI / duration * (2.0 * PI * x).sin()
    } else {
        0.0
    }
}

/// The segment of a knot list that contains `t`: `Err(value)` outside the ramps (before the
/// first, after the last knot, or no knots → 0), `Ok(i)` for the ramp from knot `i` to `i + 1`.
#[inline]
fn knot_segment(knots: &[[f64; 2]], t: f64) -> Result<usize, f64> {
    let n = knots.len();
    // Number of knots with time ≤ t (knot times are strictly increasing).
    let idx = knots.partition_point(|k| k[0] <= t);
    match (knots.first(), knots.last()) {
        (Some(first), _) if idx == 0 => Err(first[1]),
        (_, Some(last)) if idx == n => Err(last[1]),
        (None, _) | (_, None) => Err(0.0),
        _ => Ok(idx - 1),
    }
}

/// `KNOTS(t; …)` of MODEL.md §8 (0 for an empty list, which validation rejects).
pub fn knots_value(knots: &[[f64; 2]], t: f64) -> f64 {
    match knot_segment(knots, t) {
        Err(y) => y,
        Ok(i) => ramp(
            t,
            knots[i][0],
            knots[i + 1][0],
            knots[i][1],
            knots[i + 1][1],
        ),
    }
}

/// Time derivative of [`knots_value`] (continuous: every ramp starts and ends with zero slope).
pub(crate) fn knots_rate(knots: &[[f64; 2]], t: f64) -> f64 {
    match knot_segment(knots, t) {
        Err(_) => 0.0,
        Ok(i) => ramp_rate(
            t,
            knots[i][0],
            knots[i + 1][0],
            knots[i][1],
            knots[i + 1][1],
        ),
    }
}

/// Peak |rate| of a RAMP of height `dy` over `dt`: `1.5 |dy|/dt` (SS' peaks at mid-ramp).
#[inline]
fn ramp_peak_rate(dy: f64, dt: f64) -> f64 {
    1.5 * dy.abs() / dt
}

/// Peak |acceleration| of a RAMP: `6 |dy|/dt²` (at its ends; the ramp is C1, not C2).
#[inline]
fn ramp_peak_accel(dy: f64, dt: f64) -> f64 {
    6.0 * dy.abs() / (dt * dt)
}

impl Profile {
    /// `y(t) = value`.
    pub const fn constant(value: f64) -> Self {
        Profile::Constant { value }
    }

    /// A knot profile from `(time_s, value)` pairs.
    pub fn knots(points: &[(f64, f64)]) -> Self {
        Profile::Knots {
            knots: points.iter().map(|&(t, y)| [t, y]).collect(),
        }
    }

    /// The sum of `terms`.
    pub fn sum(terms: Vec<Profile>) -> Self {
        Profile::Sum { terms }
    }

    /// The profile value at time `t` \[s\].
    pub fn value(&self, t: f64) -> f64 {
        match self {
            Profile::Constant { value } => *value,
            Profile::Step { t_s, before, after } => {
                if t >= *t_s {
                    *after
                } else {
                    *before
                }
            }
            Profile::Ramp {
                t0_s,
                t1_s,
                from,
                to,
            } => ramp(t, *t0_s, *t1_s, *from, *to),
            Profile::Knots { knots } => knots_value(knots, t),
            Profile::Bump {
                t0_s,
                duration_s,
                peak,
            } => bump(t, *t0_s, *duration_s, *peak),
            Profile::Sum { terms } => terms.iter().map(|p| p.value(t)).sum(),
        }
    }

    /// The analytic time derivative at `t` [unit/s]. A step contributes 0 (its impulse at `t_s`
    /// is not representable; [`Self::max_abs_rate`] reports it as infinite).
    pub fn derivative(&self, t: f64) -> f64 {
        match self {
            Profile::Constant { .. } | Profile::Step { .. } => 0.0,
            Profile::Ramp {
                t0_s,
                t1_s,
                from,
                to,
            } => ramp_rate(t, *t0_s, *t1_s, *from, *to),
            Profile::Knots { knots } => knots_rate(knots, t),
            Profile::Bump {
                t0_s,
                duration_s,
                peak,
            } => bump_rate(t, *t0_s, *duration_s, *peak),
            Profile::Sum { terms } => terms.iter().map(|p| p.derivative(t)).sum(),
        }
    }

    /// `(min, max)` of the value over all time: exact for every kind except `sum`, for which it
    /// is the sum of the terms' ranges (a bound that is exact when the extremes coincide).
    pub fn value_range(&self) -> (f64, f64) {
        match self {
            Profile::Constant { value } => (*value, *value),
            Profile::Step { before, after, .. } => (before.min(*after), before.max(*after)),
            Profile::Ramp { from, to, .. } => (from.min(*to), from.max(*to)),
            // Each RAMP is monotone between its knots, so the extremes are knot values.
            Profile::Knots { knots } => knots
                .iter()
                .map(|k| k[1])
                .fold(None, |acc: Option<(f64, f64)>, y| match acc {
                    None => Some((y, y)),
                    Some((lo, hi)) => Some((lo.min(y), hi.max(y))),
                })
                .unwrap_or((0.0, 0.0)),
            Profile::Bump { peak, .. } => (peak.min(0.0), peak.max(0.0)),
            Profile::Sum { terms } => terms.iter().fold((0.0, 0.0), |(lo, hi), p| {
                let (a, b) = p.value_range();
                (lo + a, hi + b)
            }),
        }
    }

    /// `max |y(t)|` over all time (a bound for `sum`, see [`Self::value_range`]).
    pub fn max_abs_value(&self) -> f64 {
        let (lo, hi) = self.value_range();
        lo.abs().max(hi.abs())
    }

    /// `max |y_dot(t)|`: `1.5 |dy|/dt` per ramp or knot segment, `pi |peak|/duration` for a bump,
    /// infinite for a step with a jump, 0 for a constant; for `sum` the sum of the terms' maxima
    /// (an upper bound).
    pub fn max_abs_rate(&self) -> f64 {
        match self {
            Profile::Constant { .. } => 0.0,
            Profile::Step { before, after, .. } => {
                if before == after {
                    0.0
                } else {
                    f64::INFINITY
                }
            }
            Profile::Ramp {
                t0_s,
                t1_s,
                from,
                to,
            } => ramp_peak_rate(to - from, t1_s - t0_s),
            Profile::Knots { knots } => knots
                .windows(2)
                .map(|w| ramp_peak_rate(w[1][1] - w[0][1], w[1][0] - w[0][0]))
                .fold(0.0, f64::max),
            Profile::Bump {
                duration_s, peak, ..
            } => PI * peak.abs() / duration_s,
            Profile::Sum { terms } => terms.iter().map(Profile::max_abs_rate).sum(),
        }
    }

    /// `max |y_ddot(t)|`: `6 |dy|/dt²` per ramp or knot segment (reached at the segment ends,
    /// where the acceleration jumps: the profiles are C1), `2 pi² |peak|/duration²` for a bump,
    /// infinite for a step with a jump; for `sum` the sum of the terms' maxima (an upper bound).
    pub fn max_abs_accel(&self) -> f64 {
        match self {
            Profile::Constant { .. } => 0.0,
            Profile::Step { before, after, .. } => {
                if before == after {
                    0.0
                } else {
                    f64::INFINITY
                }
            }
            Profile::Ramp {
                t0_s,
                t1_s,
                from,
                to,
            } => ramp_peak_accel(to - from, t1_s - t0_s),
            Profile::Knots { knots } => knots
                .windows(2)
                .map(|w| ramp_peak_accel(w[1][1] - w[0][1], w[1][0] - w[0][0]))
                .fold(0.0, f64::max),
            Profile::Bump {
                duration_s, peak, ..
            } => 2.0 * PI * PI * peak.abs() / (duration_s * duration_s),
            Profile::Sum { terms } => terms.iter().map(Profile::max_abs_accel).sum(),
        }
    }

    /// Intervals over which the profile changes smoothly (ramps, knot segments with different
    /// end values, bumps), in the order they appear in the document.
    pub fn transitions(&self) -> Vec<Transition> {
        let mut out = Vec::new();
        self.collect_transitions(&mut out);
        out
    }

    fn collect_transitions(&self, out: &mut Vec<Transition>) {
        match self {
            Profile::Constant { .. } | Profile::Step { .. } => {}
            Profile::Ramp {
                t0_s,
                t1_s,
                from,
                to,
            } => {
                if from != to {
                    out.push(Transition {
                        start_s: *t0_s,
                        end_s: *t1_s,
                    });
                }
            }
            Profile::Knots { knots } => {
                for w in knots.windows(2) {
                    if w[0][1] != w[1][1] {
                        out.push(Transition {
                            start_s: w[0][0],
                            end_s: w[1][0],
                        });
                    }
                }
            }
            Profile::Bump {
                t0_s,
                duration_s,
                peak,
            } => {
                if *peak != 0.0 {
                    out.push(Transition {
                        start_s: *t0_s,
                        end_s: t0_s + duration_s,
                    });
                }
            }
            Profile::Sum { terms } => {
                for p in terms {
                    p.collect_transitions(out);
                }
            }
        }
    }

    /// Times of the steps (with a jump) in the profile, in document order.
    pub fn step_times(&self) -> Vec<f64> {
        let mut out = Vec::new();
        self.collect_steps(&mut out);
        out
    }

    fn collect_steps(&self, out: &mut Vec<f64>) {
        match self {
            Profile::Step { t_s, before, after } if before != after => out.push(*t_s),
            Profile::Sum { terms } => {
                for p in terms {
                    p.collect_steps(out);
                }
            }
            _ => {}
        }
    }

    /// The first step (in document order) whose time lies strictly inside a smooth transition of
    /// the same profile, i.e. "a step before its ramp ends" (only possible in a `sum`). A step at
    /// a transition's start or end is not reported.
    pub fn step_during_transition(&self) -> Option<StepDuringTransition> {
        let transitions = self.transitions();
        self.step_times().into_iter().find_map(|t_s| {
            transitions
                .iter()
                .find(|tr| tr.start_s < t_s && t_s < tr.end_s)
                .map(|&transition| StepDuringTransition {
                    step_s: t_s,
                    transition,
                })
        })
    }

    /// Reject a step inside a transition ([`Self::step_during_transition`]); the error names the
    /// step's `t_s` under `field`.
    pub fn validate_no_step_during_transition(
        &self,
        v: &Validator,
        field: &str,
    ) -> Result<(), ConfigError> {
        match self.step_during_transition() {
            None => Ok(()),
            Some(s) => Err(v.error(
                &format!("{field}.t_s"),
                s.step_s,
                &format!(
                    "step lies inside the transition over [{}, {}] s of the same profile",
                    s.transition.start_s, s.transition.end_s
                ),
            )),
        }
    }

    /// Validate the profile; `field` is its path in the caller's document (e.g.
    /// `commands.alpha_deg`) and every error names the offending sub-field and value:
    /// all numbers finite, ramp `t1_s > t0_s`, at least one knot, knot times strictly
    /// increasing, bump `duration_s > 0`, at least one term in a sum.
    pub fn validate(&self, v: &Validator, field: &str) -> Result<(), ConfigError> {
        let f = |name: &str| format!("{field}.{name}");
        match self {
            Profile::Constant { value } => {
                v.finite(&f("value"), *value)?;
            }
            Profile::Step { t_s, before, after } => {
                v.finite(&f("t_s"), *t_s)?;
                v.finite(&f("before"), *before)?;
                v.finite(&f("after"), *after)?;
            }
            Profile::Ramp {
                t0_s,
                t1_s,
                from,
                to,
            } => {
                v.finite(&f("t0_s"), *t0_s)?;
                v.finite(&f("t1_s"), *t1_s)?;
                v.finite(&f("from"), *from)?;
                v.finite(&f("to"), *to)?;
                if t1_s <= t0_s {
                    return Err(v.error(&f("t1_s"), t1_s, &format!("must be > t0_s = {t0_s}")));
                }
            }
            Profile::Knots { knots } => {
                if knots.is_empty() {
                    return Err(v.error(&f("knots"), "[]", "must contain at least one knot"));
                }
                let mut previous: Option<f64> = None;
                for (i, k) in knots.iter().enumerate() {
                    let t = v.finite(&format!("{field}.knots[{i}][0]"), k[0])?;
                    v.finite(&format!("{field}.knots[{i}][1]"), k[1])?;
                    if let Some(p) = previous {
                        if t <= p {
                            return Err(v.error(
                                &format!("{field}.knots[{i}][0]"),
                                t,
                                &format!(
                                    "knot times must be strictly increasing (previous knot time {p})"
                                ),
                            ));
                        }
                    }
                    previous = Some(t);
                }
            }
            Profile::Bump {
                t0_s,
                duration_s,
                peak,
            } => {
                v.finite(&f("t0_s"), *t0_s)?;
                v.positive(&f("duration_s"), *duration_s)?;
                v.finite(&f("peak"), *peak)?;
            }
            Profile::Sum { terms } => {
                if terms.is_empty() {
                    return Err(v.error(&f("terms"), "[]", "must contain at least one term"));
                }
                for (i, p) in terms.iter().enumerate() {
                    p.validate(v, &format!("{field}.terms[{i}]"))?;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_end_values_and_mid_rate() {
        assert_eq!(ramp(0.0, 1.0, 3.0, 2.0, 6.0), 2.0);
        assert_eq!(ramp(1.0, 1.0, 3.0, 2.0, 6.0), 2.0);
        assert_eq!(ramp(3.0, 1.0, 3.0, 2.0, 6.0), 6.0);
        assert_eq!(ramp(9.0, 1.0, 3.0, 2.0, 6.0), 6.0);
        assert_eq!(ramp_rate(2.0, 1.0, 3.0, 2.0, 6.0), 1.5 * 4.0 / 2.0);
    }

    #[test]
    fn single_knot_and_empty_list() {
        let p = Profile::knots(&[(2.0, 5.0)]);
        assert_eq!(p.value(-1.0), 5.0);
        assert_eq!(p.value(2.0), 5.0);
        assert_eq!(p.value(10.0), 5.0);
        assert_eq!(p.derivative(2.0), 0.0);
        assert_eq!(knots_value(&[], 1.0), 0.0);
    }

    #[test]
    fn step_takes_new_value_at_its_time() {
        let p = Profile::Step {
            t_s: 5.0,
            before: 1.0,
            after: 3.0,
        };
        assert_eq!(p.value(4.999_999), 1.0);
        assert_eq!(p.value(5.0), 3.0);
        assert_eq!(p.max_abs_rate(), f64::INFINITY);
    }

    #[test]
    fn bump_is_zero_outside_and_peaks_mid_way() {
        assert_eq!(bump(5.9, 6.0, 4.0, 45.0), 0.0);
        assert_eq!(bump(10.1, 6.0, 4.0, 45.0), 0.0);
        assert!((bump(8.0, 6.0, 4.0, 45.0) - 45.0).abs() < 1e-12);
        assert!(bump(10.0, 6.0, 4.0, 45.0).abs() < 1e-12);
    }
}
