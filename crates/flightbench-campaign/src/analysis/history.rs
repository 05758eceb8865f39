//! `campaign history DIR…`: the nightly campaigns side by side — per night the failure rate,
//! the divergence rate and the p50/p95 of every verdict metric (a run that did not complete
//! counts as the worst value, as in [`crate::compare`]) — with each night judged against the
//! night before it by the campaign verdict; the nights whose verdict is a regression are
//! marked. Written as `history.json` data and a self-contained `history.html` page.

use crate::compare::{compare, oriented, Verdict};
use crate::directory::CampaignDir;
use crate::metric::Metric;
use crate::record::{RunRecord, RunStatus};
use crate::stats::quantile_sorted;
use crate::CampaignError;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::PathBuf;

/// A metric's percentiles on one night (`None`: the worst value, e.g. more than 5 % diverged).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NightMetric {
    pub p50: Option<f64>,
    pub p95: Option<f64>,
}

/// One night.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Night {
    pub dir: String,
    /// The directory's name (the dated name `campaign run` gives it).
    pub label: String,
    pub spec_hash: String,
    pub runs: usize,
    pub failure_rate: f64,
    pub diverged_rate: f64,
    pub metrics: BTreeMap<String, NightMetric>,
    /// Judged against the previous night (`None` for the first).
    pub regression: Option<bool>,
    pub reasons: Vec<String>,
}

/// The history of a list of nights, in the order given.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct History {
    pub metrics: Vec<String>,
    pub nights: Vec<Night>,
}

/// A metric's p-th percentile over the runs that flew, with a run that did not complete (or a
/// value "never") at the worst; `None` when that percentile is the worst value.
fn percentile(records: &[RunRecord], m: &Metric, p: f64) -> Option<f64> {
    let sign = m.worse_sign();
    quantile_sorted(&oriented(records, m), p)
        .filter(|x| x.is_finite())
        .map(|x| sign * x)
}

/// The history of `dirs` (oldest first). Each must be a complete campaign; the metrics are the
/// verdict metrics of the newest night.
pub fn history(dirs: &[PathBuf]) -> Result<History, CampaignError> {
    if dirs.is_empty() {
        return Err(CampaignError::Usage {
            message: "campaign history needs at least one campaign directory".into(),
        });
    }
    let opened: Vec<CampaignDir> = dirs
        .iter()
        .map(|d| CampaignDir::open(d))
        .collect::<Result<_, _>>()?;
    let metrics: Vec<Metric> = opened
        .last()
        .map(|d| d.manifest.spec.verdict.metrics.clone())
        .unwrap_or_default();
    let mut nights = Vec::new();
    for (k, d) in opened.iter().enumerate() {
        let n = d.records.len();
        let rate = |f: &dyn Fn(&RunRecord) -> bool| {
            if n == 0 {
                0.0
            } else {
                d.records.iter().filter(|r| f(r)).count() as f64 / n as f64
            }
        };
        let verdict: Option<Verdict> = match k {
            0 => None,
            _ => Some(compare(&dirs[k], &dirs[k - 1])?),
        };
        nights.push(Night {
            dir: dirs[k].display().to_string(),
            label: dirs[k].file_name().map_or_else(
                || dirs[k].display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            ),
            spec_hash: d.manifest.spec_hash.clone(),
            runs: n,
            failure_rate: rate(&|r| !r.passed),
            diverged_rate: rate(&|r| matches!(r.status, RunStatus::Diverged { .. })),
            metrics: metrics
                .iter()
                .map(|m| {
                    (
                        m.name(),
                        NightMetric {
                            p50: percentile(&d.records, m, 0.5),
                            p95: percentile(&d.records, m, 0.95),
                        },
                    )
                })
                .collect(),
            regression: verdict.as_ref().map(|v| v.regression),
            reasons: verdict.map(|v| v.reasons).unwrap_or_default(),
        });
    }
    Ok(History {
        metrics: metrics.iter().map(Metric::name).collect(),
        nights,
    })
}

impl History {
    pub fn to_json(&self) -> String {
        crate::output::pretty_json(self)
    }

    /// The nights whose verdict against the night before is a regression.
    pub fn regressions(&self) -> Vec<&Night> {
        self.nights
            .iter()
            .filter(|n| n.regression == Some(true))
            .collect()
    }

    /// A markdown table, one row per night.
    pub fn to_markdown(&self) -> String {
        let mut m =
            String::from("## Campaign history\n\n| night | runs | failure rate | diverged |");
        for name in &self.metrics {
            let _ = write!(m, " {name} p50 | {name} p95 |");
        }
        m.push_str(" verdict |\n|---|---|---|---|");
        for _ in &self.metrics {
            m.push_str("---|---|");
        }
        m.push_str("---|\n");
        let f = |v: Option<f64>| v.map_or_else(|| "∞ (worst)".into(), |x| format!("{x:.4}"));
        for n in &self.nights {
            let _ = write!(
                m,
                "| {} | {} | {:.2} % | {:.2} % |",
                n.label,
                n.runs,
                n.failure_rate * 100.0,
                n.diverged_rate * 100.0
            );
            for name in &self.metrics {
                let q = n.metrics.get(name);
                let _ = write!(
                    m,
                    " {} | {} |",
                    f(q.and_then(|q| q.p50)),
                    f(q.and_then(|q| q.p95))
                );
            }
            let _ = writeln!(
                m,
                " {} |",
                match n.regression {
                    None => "first night".to_string(),
                    Some(false) => "no regression".to_string(),
                    Some(true) => format!("**REGRESSION**: {}", n.reasons.join("; ")),
                }
            );
        }
        m
    }
}
