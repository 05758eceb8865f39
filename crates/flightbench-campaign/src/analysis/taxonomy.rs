//! The failure taxonomy of a campaign: why the runs that did not pass did not pass, kept in
//! three classes that mean different things.
//!
//! * **diverged** (by reason) and **step budget**: the closed loop left the model's domain
//!   (MODEL.md §7) or did not finish — failures of the control law;
//! * **pass criteria missed** (by criterion): the run completed but a per-run criterion on a
//!   §9 metric failed (a run may miss several);
//! * **invalid draws**: the dispersed scenario could not be built or trimmed (§6). These never
//!   flew, so they say nothing about the control law: they are a property of the dispersion
//!   set (its ranges reach cases without an equilibrium) and are reported as such.
//!
//! Reasons are grouped with their numbers blanked (`alpha … deg out of range`), so runs that
//! diverged the same way land in one class whatever the value at which they stopped.

use crate::record::{RunRecord, RunStatus};
use serde::Serialize;
use std::collections::BTreeMap;

/// How many runs fell in one class, with the first few of them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClassCount {
    /// The reason or criterion.
    pub class: String,
    pub runs: usize,
    /// The lowest indices of the class (at most [`EXAMPLES`]).
    pub example_runs: Vec<u64>,
}

/// Indices listed per class.
pub const EXAMPLES: usize = 5;

/// The invalid draws, reported as a property of the dispersion set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InvalidDraws {
    pub runs: usize,
    /// Of all runs.
    pub fraction: f64,
    pub by_reason: Vec<ClassCount>,
    pub statement: String,
}

/// The taxonomy (`summary.json` → `taxonomy`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Taxonomy {
    /// Runs that flew (everything but invalid draws).
    pub flown: usize,
    /// Runs that flew and did not pass, over the runs that flew: the control law's failure rate.
    pub control_law_failure_rate: f64,
    pub diverged: Vec<ClassCount>,
    /// Runs stopped by the campaign's step budget.
    pub budget: usize,
    /// Completed runs that missed at least one criterion.
    pub criteria_missed_runs: usize,
    /// Per criterion, among the completed runs.
    pub criteria_missed: Vec<ClassCount>,
    pub invalid: InvalidDraws,
}

/// `text` with its numbers blanked to `…` (a number is a digit run, with sign, point and
/// exponent, not glued to a name such as `a_scale[3]` or `w2`).
pub(crate) fn reason_class(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::new();
    let mut i = 0;
    while i < c.len() {
        let glued = i > 0 && (c[i - 1].is_alphanumeric() || matches!(c[i - 1], '_' | '[' | '.'));
        let signed = matches!(c[i], '-' | '+') && c.get(i + 1).is_some_and(|d| d.is_ascii_digit());
        if !glued && (c[i].is_ascii_digit() || signed) {
            let mut j = i + 1;
            while j < c.len()
                && (c[j].is_ascii_digit()
                    || c[j] == '.'
                    || ((c[j] == 'e' || c[j] == 'E')
                        && c.get(j + 1)
                            .is_some_and(|d| d.is_ascii_digit() || *d == '-')))
            {
                j += if c[j] == 'e' || c[j] == 'E' { 2 } else { 1 };
            }
            // A trailing point ends the sentence, not the number.
            if c[j - 1] == '.' {
                j -= 1;
            }
            out.push('…');
            i = j;
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

fn counts<'a>(items: impl Iterator<Item = (String, u64)> + 'a) -> Vec<ClassCount> {
    let mut m: BTreeMap<String, (usize, Vec<u64>)> = BTreeMap::new();
    for (class, index) in items {
        let e = m.entry(class).or_default();
        e.0 += 1;
        if e.1.len() < EXAMPLES {
            e.1.push(index);
        }
    }
    let mut v: Vec<ClassCount> = m
        .into_iter()
        .map(|(class, (runs, example_runs))| ClassCount {
            class,
            runs,
            example_runs,
        })
        .collect();
    v.sort_by(|a, b| b.runs.cmp(&a.runs).then_with(|| a.class.cmp(&b.class)));
    v
}

impl Taxonomy {
    /// The taxonomy of records sorted by index; `criteria` are the spec's pass criteria as
    /// written (so a criterion no run missed is listed with 0).
    pub fn of(records: &[RunRecord], criteria: &[String]) -> Self {
        let n = records.len();
        let flown: Vec<&RunRecord> = records
            .iter()
            .filter(|r| !matches!(r.status, RunStatus::Invalid { .. }))
            .collect();
        let diverged = counts(records.iter().filter_map(|r| match &r.status {
            RunStatus::Diverged { reason, .. } => Some((reason_class(reason), r.index)),
            _ => None,
        }));
        let completed = || records.iter().filter(|r| r.status == RunStatus::Completed);
        let mut criteria_missed: Vec<ClassCount> = criteria
            .iter()
            .map(|c| {
                let hit: Vec<u64> = completed()
                    .filter(|r| r.failed_criteria.contains(c))
                    .map(|r| r.index)
                    .collect();
                ClassCount {
                    class: c.clone(),
                    runs: hit.len(),
                    example_runs: hit.into_iter().take(EXAMPLES).collect(),
                }
            })
            .collect();
        criteria_missed.sort_by_key(|c| std::cmp::Reverse(c.runs));
        let invalid_by = counts(records.iter().filter_map(|r| match &r.status {
            RunStatus::Invalid { reason } => Some((reason_class(reason), r.index)),
            _ => None,
        }));
        let invalid_n = n - flown.len();
        let fraction = if n == 0 {
            0.0
        } else {
            invalid_n as f64 / n as f64
        };
        let statement = if invalid_n == 0 {
            "every draw of the dispersion set could be built and trimmed".to_string()
        } else {
            format!(
                "{invalid_n} of {n} draws ({:.2} %) have no valid scenario or trim: a property of \
                 the dispersion set (its ranges reach cases without an equilibrium), not a \
                 failure of the control law; they are left out of the control-law failure rate \
                 and of the sensitivity to failure",
                fraction * 100.0
            )
        };
        let failed_flown = flown.iter().filter(|r| !r.passed).count();
        Self {
            flown: flown.len(),
            control_law_failure_rate: if flown.is_empty() {
                0.0
            } else {
                failed_flown as f64 / flown.len() as f64
            },
            diverged,
            budget: records
                .iter()
                .filter(|r| matches!(r.status, RunStatus::Budget { .. }))
                .count(),
            criteria_missed_runs: completed()
                .filter(|r| !r.failed_criteria.is_empty())
                .count(),
            criteria_missed,
            invalid: InvalidDraws {
                runs: invalid_n,
                fraction,
                by_reason: invalid_by,
                statement,
            },
        }
    }

    /// Diverged runs in all.
    pub fn diverged_runs(&self) -> usize {
        self.diverged.iter().map(|c| c.runs).sum()
    }

    /// One line for the headline: `3 diverged (alpha … deg out of range: 3), 12 missed
    /// criteria (rmse_deg < 1.5: 12), 1 invalid draw (dispersion set)`.
    pub fn headline(&self) -> String {
        let list = |v: &[ClassCount]| {
            v.iter()
                .filter(|c| c.runs > 0)
                .map(|c| format!("{}: {}", c.class, c.runs))
                .collect::<Vec<_>>()
                .join("; ")
        };
        let mut parts = vec![format!("{} diverged", self.diverged_runs())];
        if self.diverged_runs() > 0 {
            parts[0].push_str(&format!(" ({})", list(&self.diverged)));
        }
        if self.budget > 0 {
            parts.push(format!("{} cut by the step budget", self.budget));
        }
        let mut c = format!("{} missed pass criteria", self.criteria_missed_runs);
        if self.criteria_missed_runs > 0 {
            c.push_str(&format!(" ({})", list(&self.criteria_missed)));
        }
        parts.push(c);
        parts.push(format!(
            "{} invalid draws (a property of the dispersion set)",
            self.invalid.runs
        ));
        parts.join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reasons_group_whatever_the_value_but_keep_names() {
        assert_eq!(
            reason_class("alpha 93.21 deg out of range"),
            "alpha … deg out of range"
        );
        assert_eq!(
            reason_class("ground contact (h = -1.5 m)"),
            "ground contact (h = … m)"
        );
        assert_eq!(
            reason_class("unsteady.a_scale[3] = 5e-3: trim failed at 12 iterations."),
            "unsteady.a_scale[3] = …: trim failed at … iterations."
        );
        assert_eq!(
            reason_class("non-finite state `w2`"),
            "non-finite state `w2`"
        );
    }
}
