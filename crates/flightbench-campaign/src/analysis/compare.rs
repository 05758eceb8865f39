//! `campaign compare CURRENT --baseline BASELINE`: the verdict of a campaign against a
//! baseline campaign.
//!
//! Per verdict metric (all "lower is better" or "higher is better", see
//! [`crate::metric::Better`]), over the runs that flew — a run that diverged or was cut by the
//! step budget, and a value "never", count as the *worst* value, so that percentiles and
//! verdicts cannot improve because more runs diverged (survivorship); invalid draws never flew
//! and are left out of the metrics (the failure rate counts them):
//! * the median regresses when it worsens by more than `p50_rel` **and** a two-sided test
//!   rejects "no change" at level `alpha` (a shift that is both material and significant): the
//!   paired Wilcoxon signed-rank test on the run-by-run differences when run *i* flies the same
//!   draws in both campaigns (same seed, run count and dispersed targets), else the
//!   Mann–Whitney U test;
//! * the metric regresses when more runs end at its worst value (diverged, cut, or "never")
//!   than the allowed failure-rate increase `failure_rate_abs` permits — so a change that makes
//!   more runs diverge is a regression in every metric, whatever the survivors look like;
//! * the 95th percentile regresses when it worsens by more than `p95_rel`;
//! * the maximum regresses when it worsens by more than `max_rel`.
//!
//! Relative shifts are `(current − baseline)/max(|baseline|, abs_floor)` in the worse
//! direction. The failure rate regresses when it rises by more than `failure_rate_abs`. The
//! Kolmogorov–Smirnov statistic is reported alongside. The thresholds are those of the
//! current campaign's `[verdict]` table. The current campaign's pass rate is stated as an
//! order-statistics (Clopper–Pearson) lower bound at the configured confidence. When the spec
//! hashes differ, the verdict lists what changed (spec fields and base scenario entries).

use crate::directory::CampaignDir;
use crate::metric::{Better, Metric};
use crate::output::{Manifest, Shard};
use crate::record::{RunRecord, RunStatus};
use crate::spec::VerdictSpec;
use crate::stats::{
    kolmogorov_smirnov, mann_whitney, quantile_sorted, wilcoxon_signed_rank, TwoSample,
};
use crate::summary::Demonstrated;
use crate::CampaignError;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::Path;

/// The three compared order statistics of one sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quantiles {
    pub n: usize,
    pub p50: Option<f64>,
    pub p95: Option<f64>,
    pub max: Option<f64>,
}

/// The verdict on one metric.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricVerdict {
    pub metric: String,
    pub better: String,
    pub baseline: Quantiles,
    pub current: Quantiles,
    /// Relative worsening (positive = worse) of p50, p95, max.
    pub p50_shift: Option<f64>,
    pub p95_shift: Option<f64>,
    pub max_shift: Option<f64>,
    pub mann_whitney: Option<TwoSample>,
    pub kolmogorov_smirnov: Option<TwoSample>,
    /// The paired test on run-by-run differences (current − baseline, worse positive), when the
    /// campaigns fly the same draws.
    pub wilcoxon: Option<TwoSample>,
    /// Runs at the metric's worst value (did not complete, or "never") in each campaign.
    pub worst_runs_baseline: usize,
    pub worst_runs_current: usize,
    pub regressed: bool,
    pub reasons: Vec<String>,
}

/// The failure-rate comparison.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FailureRate {
    pub baseline: f64,
    pub current: f64,
    pub change: f64,
    pub allowed_increase: f64,
    pub regressed: bool,
}

/// The whole verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    pub current: String,
    pub baseline: String,
    pub current_hash: String,
    pub baseline_hash: String,
    /// The two campaigns have the same spec hash (same dispersions and base scenario).
    pub same_spec: bool,
    pub regression: bool,
    /// Every reason for a regression, naming the metric.
    pub reasons: Vec<String>,
    /// Caveats on reading the verdict (e.g. the two campaigns drew different cases).
    pub notes: Vec<String>,
    pub failure_rate: FailureRate,
    /// Run *i* flies the same draws in both campaigns: the median uses the paired test.
    pub paired: bool,
    pub metrics: Vec<MetricVerdict>,
    pub demonstrated: Demonstrated,
    /// What differs between the two specs (empty when the hashes agree).
    pub spec_changes: Vec<SpecChange>,
}

/// One difference between the baseline's and the current campaign's spec.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpecChange {
    /// `spec.dispersions[3].dist.sigma`, `base scenario: controller.a1`.
    pub path: String,
    /// The value as JSON (`None`: absent on that side).
    pub baseline: Option<String>,
    pub current: Option<String>,
}

/// The leaves of a JSON value by path.
fn leaves(prefix: &str, v: &serde_json::Value, out: &mut BTreeMap<String, String>) {
    match v {
        serde_json::Value::Object(o) => {
            for (k, x) in o {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                leaves(&p, x, out);
            }
        }
        serde_json::Value::Array(a) if a.iter().any(|x| x.is_object() || x.is_array()) => {
            for (i, x) in a.iter().enumerate() {
                leaves(&format!("{prefix}[{i}]"), x, out);
            }
        }
        other => {
            out.insert(prefix.to_string(), other.to_string());
        }
    }
}

/// The differences between two manifests' effective specs and resolved base scenarios.
pub fn spec_changes(baseline: &Manifest, current: &Manifest) -> Vec<SpecChange> {
    let mut b = BTreeMap::new();
    let mut c = BTreeMap::new();
    let json = |m: &Manifest| serde_json::to_value(&m.spec).unwrap_or_default();
    leaves("spec", &json(baseline), &mut b);
    leaves("spec", &json(current), &mut c);
    let toml_json = |t: &str| {
        toml::from_str::<toml::Value>(t)
            .ok()
            .and_then(|v| serde_json::to_value(v).ok())
            .unwrap_or_default()
    };
    leaves(
        "base scenario",
        &toml_json(&baseline.base_scenario_toml),
        &mut b,
    );
    leaves(
        "base scenario",
        &toml_json(&current.base_scenario_toml),
        &mut c,
    );
    let keys: std::collections::BTreeSet<&String> = b.keys().chain(c.keys()).collect();
    keys.into_iter()
        .filter(|k| b.get(*k) != c.get(*k))
        .map(|k| SpecChange {
            path: k.clone(),
            baseline: b.get(k).cloned(),
            current: c.get(k).cloned(),
        })
        .collect()
}

/// A finished, whole campaign: a verdict on part of one (an interrupted run or a single shard)
/// would compare a different set of runs with the baseline's.
fn load(dir: &Path) -> Result<(Manifest, Vec<RunRecord>), CampaignError> {
    let d = CampaignDir::open(dir)?;
    let m = d.manifest;
    let usage = |what: String| CampaignError::Usage {
        message: format!("{}: {what}", dir.display()),
    };
    if m.shard != Shard::ALL {
        return Err(usage(format!(
            "holds shard {} only; merge the shards (`flightbench campaign merge`) and compare \
             the merged directory",
            m.shard
        )));
    }
    if m.state != crate::output::ManifestState::Complete {
        return Err(usage(format!(
            "the campaign is not complete (state `{}`); finish it with `campaign run … --resume`",
            m.state
        )));
    }
    let r = d.records;
    // N >= 1 is validated, so this also refuses a directory without runs.
    if r.len() as u64 != m.spec.runs {
        return Err(usage(format!(
            "holds {} of its {} runs; finish it with `campaign run … --resume`",
            r.len(),
            m.spec.runs
        )));
    }
    Ok((m, r))
}

/// A run's value of a metric in the worse-is-larger orientation: +∞ (the worst) when the run
/// did not complete (diverged, cut by the budget) or the value is "never"; `None` for an
/// invalid draw (it never flew).
fn oriented_value(r: &RunRecord, m: &Metric) -> Option<f64> {
    r.metrics.as_ref()?;
    let sign = m.worse_sign();
    Some(match (&r.status, r.metric(m)) {
        (RunStatus::Completed, Some(x)) => sign * x,
        _ => f64::INFINITY,
    })
}

/// Values of a metric over the runs that flew, oriented ([`oriented_value`]), sorted.
pub(crate) fn oriented(records: &[RunRecord], m: &Metric) -> Vec<f64> {
    let mut v: Vec<f64> = records
        .iter()
        .filter_map(|r| oriented_value(r, m))
        .collect();
    v.sort_by(f64::total_cmp);
    v
}

/// Run-by-run differences current − baseline (oriented, worse positive) of the runs that flew
/// in both; two worst values differ by nothing.
fn paired_differences(base: &[RunRecord], cur: &[RunRecord], m: &Metric) -> Vec<f64> {
    let b: BTreeMap<u64, &RunRecord> = base.iter().map(|r| (r.index, r)).collect();
    cur.iter()
        .filter_map(|r| {
            let (x, y) = (oriented_value(r, m)?, oriented_value(b.get(&r.index)?, m)?);
            Some(if x == y { 0.0 } else { x - y })
        })
        .collect()
}

fn quantiles(v: &[f64], sign: f64) -> Quantiles {
    let back = |x: Option<f64>| x.map(|x| sign * x).filter(|x| x.is_finite());
    Quantiles {
        n: v.len(),
        p50: back(quantile_sorted(v, 0.5)),
        p95: back(quantile_sorted(v, 0.95)),
        max: back(v.last().copied()),
    }
}

/// Relative worsening of `cur` over `base` (both oriented: larger = worse).
fn shift(base: Option<f64>, cur: Option<f64>, floor: f64) -> Option<f64> {
    let (b, c) = (base?, cur?);
    if b == c {
        return Some(0.0);
    }
    if !c.is_finite() || !b.is_finite() {
        return Some(if c > b {
            f64::INFINITY
        } else {
            f64::NEG_INFINITY
        });
    }
    Some((c - b) / b.abs().max(floor))
}

/// The verdict on one metric: quantile shifts, rank tests (paired when `paired`) and the
/// share of runs at the worst value, against the thresholds of `vd`.
fn metric_verdict(
    m: &Metric,
    vd: &VerdictSpec,
    br: &[RunRecord],
    cr: &[RunRecord],
    paired: bool,
) -> MetricVerdict {
    let sign = m.worse_sign();
    let (a, b) = (oriented(br, m), oriented(cr, m));
    let (qa, qb) = (quantiles(&a, sign), quantiles(&b, sign));
    let raw = |v: &[f64], q: f64| quantile_sorted(v, q);
    let p50 = shift(raw(&a, 0.5), raw(&b, 0.5), vd.abs_floor);
    let p95 = shift(raw(&a, 0.95), raw(&b, 0.95), vd.abs_floor);
    let mx = shift(a.last().copied(), b.last().copied(), vd.abs_floor);
    // Rank tests on the finite values mapped so that +∞ ties at the top.
    let finite = |v: &[f64]| -> Vec<f64> {
        v.iter()
            .map(|x| if x.is_finite() { *x } else { f64::MAX })
            .collect()
    };
    let mw = mann_whitney(&finite(&b), &finite(&a));
    let ks = kolmogorov_smirnov(&finite(&b), &finite(&a));
    let wx = paired
        .then(|| wilcoxon_signed_rank(&paired_differences(br, cr, m)))
        .flatten();
    let worst = |v: &[f64]| v.iter().filter(|x| x.is_infinite()).count();
    let (wa, wb) = (worst(&a), worst(&b));
    let mut why = Vec::new();
    let name = m.name();
    let pct = |x: f64| {
        if x.is_finite() {
            format!("{:+.1} %", x * 100.0)
        } else {
            "to never".into()
        }
    };
    let (test, test_name) = match wx {
        Some(t) => (Some(t), "paired Wilcoxon"),
        None => (mw, "Mann-Whitney"),
    };
    if let (Some(s), Some(t)) = (p50, test) {
        if s > vd.p50_rel && t.p_value < vd.alpha {
            why.push(format!(
                "{name}: median worse by {} (allowed {:.1} %), {test_name} p = {:.2e} < {}",
                pct(s),
                vd.p50_rel * 100.0,
                t.p_value,
                vd.alpha
            ));
        }
    }
    // Survivorship: more runs at the worst value is worse, whatever the survivors do.
    let (fa, fb) = (
        wa as f64 / a.len().max(1) as f64,
        wb as f64 / b.len().max(1) as f64,
    );
    if fb - fa > vd.failure_rate_abs + 1e-12 {
        why.push(format!(
            "{name}: {wb} of {} runs at the worst value (diverged, cut or never) against {wa} \
             of {} (+{:.2} points, allowed +{:.2})",
            b.len(),
            a.len(),
            (fb - fa) * 100.0,
            vd.failure_rate_abs * 100.0
        ));
    }
    if let Some(s) = p95 {
        if s > vd.p95_rel {
            why.push(format!(
                "{name}: p95 worse by {} (allowed {:.1} %)",
                pct(s),
                vd.p95_rel * 100.0
            ));
        }
    }
    if let Some(s) = mx {
        if s > vd.max_rel {
            why.push(format!(
                "{name}: max worse by {} (allowed {:.1} %)",
                pct(s),
                vd.max_rel * 100.0
            ));
        }
    }
    MetricVerdict {
        metric: name,
        better: match m.better() {
            Better::Higher => "higher",
            _ => "lower",
        }
        .into(),
        baseline: qa,
        current: qb,
        p50_shift: p50,
        p95_shift: p95,
        max_shift: mx,
        mann_whitney: mw,
        kolmogorov_smirnov: ks,
        wilcoxon: wx,
        worst_runs_baseline: wa,
        worst_runs_current: wb,
        regressed: !why.is_empty(),
        reasons: why,
    }
}

/// The failure rates of both campaigns and whether the rise exceeds the allowed one.
fn failure_rate(vd: &VerdictSpec, br: &[RunRecord], cr: &[RunRecord]) -> FailureRate {
    let rate = |r: &[RunRecord]| r.iter().filter(|x| !x.passed).count() as f64 / r.len() as f64;
    let (fb, fc) = (rate(br), rate(cr));
    FailureRate {
        baseline: fb,
        current: fc,
        change: fc - fb,
        allowed_increase: vd.failure_rate_abs,
        regressed: fc - fb > vd.failure_rate_abs + 1e-12,
    }
}

/// Compare two campaign directories.
pub fn compare(current: &Path, baseline: &Path) -> Result<Verdict, CampaignError> {
    let (cm, cr) = load(current)?;
    let (bm, br) = load(baseline)?;
    let vd = &cm.spec.verdict;
    let mut reasons = Vec::new();
    let mut metrics = Vec::new();
    let targets = |m: &Manifest| -> Vec<String> {
        m.spec.dispersions.iter().map(|d| d.target.path()).collect()
    };
    let paired = cm.spec.seed == bm.spec.seed
        && cm.spec.runs == bm.spec.runs
        && targets(&cm) == targets(&bm);
    for m in &vd.metrics {
        let v = metric_verdict(m, vd, &br, &cr, paired);
        reasons.extend(v.reasons.iter().cloned());
        metrics.push(v);
    }
    let fr = failure_rate(vd, &br, &cr);
    if fr.regressed {
        reasons.push(format!(
            "failure rate rose from {:.2} % to {:.2} % (allowed +{:.2} points)",
            fr.baseline * 100.0,
            fr.current * 100.0,
            vd.failure_rate_abs * 100.0
        ));
    }
    let mut crit: Vec<String> = cm.spec.pass.iter().map(|c| c.to_string()).collect();
    crit.push("no divergence".into());
    let passed = cr.iter().filter(|r| r.passed).count() as u64;
    // With the same seed and runs, run i flies the same draws in both campaigns, so every
    // shift is the change's effect on the same cases; otherwise p95, max and the failure rate
    // (which no test gates) also carry sampling noise.
    let mut notes = Vec::new();
    if cm.spec.seed != bm.spec.seed || cm.spec.runs != bm.spec.runs {
        notes.push(format!(
            "the campaigns drew different cases (seed {} vs {}, {} vs {} runs): the p95, max and \
             failure-rate checks include sampling noise; compare campaigns of one seed and run \
             count for a change-only verdict",
            cm.spec.seed, bm.spec.seed, cm.spec.runs, bm.spec.runs
        ));
    }
    let spec_changes = if cm.spec_hash == bm.spec_hash {
        Vec::new()
    } else {
        spec_changes(&bm, &cm)
    };
    Ok(Verdict {
        paired,
        spec_changes,
        current: current.display().to_string(),
        baseline: baseline.display().to_string(),
        same_spec: cm.spec_hash == bm.spec_hash,
        current_hash: cm.spec_hash,
        baseline_hash: bm.spec_hash,
        regression: !reasons.is_empty(),
        reasons,
        notes,
        failure_rate: fr,
        metrics,
        demonstrated: Demonstrated::new(
            passed,
            cr.len() as u64,
            vd.confidence,
            vd.target_pass_rate,
            &crit.join(", "),
        ),
    })
}

impl Verdict {
    pub fn to_json(&self) -> String {
        crate::output::pretty_json(self)
    }

    /// A markdown report (for CI job summaries and pull-request comments).
    pub fn to_markdown(&self) -> String {
        let f = |v: Option<f64>| v.map_or_else(|| "∞ (worst)".into(), |x| format!("{x:.4}"));
        let s = |v: Option<f64>| {
            v.map_or_else(
                || "–".into(),
                |x| {
                    if x.is_finite() {
                        format!("{:+.1} %", x * 100.0)
                    } else {
                        "∞".into()
                    }
                },
            )
        };
        let mut m = String::new();
        let _ = writeln!(
            m,
            "## Campaign verdict: {}\n",
            if self.regression {
                "REGRESSION"
            } else {
                "no regression"
            }
        );
        let _ = writeln!(
            m,
            "Current `{}` vs baseline `{}`{}.\n",
            self.current,
            self.baseline,
            if self.same_spec {
                ""
            } else {
                " (different spec hashes: the campaign spec — dispersions, criteria, thresholds — or the base scenario changed)"
            }
        );
        if !self.spec_changes.is_empty() {
            let _ = writeln!(m, "What changed in the spec (baseline → current):\n");
            for c in &self.spec_changes {
                let _ = writeln!(
                    m,
                    "- `{}`: {} → {}",
                    c.path,
                    c.baseline.as_deref().unwrap_or("(absent)"),
                    c.current.as_deref().unwrap_or("(absent)")
                );
            }
            m.push('\n');
        }
        for r in &self.reasons {
            let _ = writeln!(m, "- **{r}**");
        }
        if !self.reasons.is_empty() {
            m.push('\n');
        }
        for n in &self.notes {
            let _ = writeln!(m, "> Note: {n}\n");
        }
        let _ = writeln!(
            m,
            "Failure rate: {:.2} % → {:.2} % (allowed +{:.2} points).\n",
            self.failure_rate.baseline * 100.0,
            self.failure_rate.current * 100.0,
            self.failure_rate.allowed_increase * 100.0
        );
        let _ = writeln!(m, "{}\n", self.demonstrated.statement);
        let _ = writeln!(
            m,
            "Values of runs that diverged or were cut count as the worst (∞); {}.\n",
            if self.paired {
                "run i flies the same draws in both campaigns, so the median is judged by the paired Wilcoxon signed-rank test"
            } else {
                "the campaigns fly different draws, so the median is judged by the Mann-Whitney test"
            }
        );
        m.push_str("| metric | p50 base | p50 now | Δp50 | p95 base | p95 now | Δp95 | max base | max now | Δmax | worst runs | Wilcoxon p | MWU p | KS D | verdict |\n");
        m.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
        for v in &self.metrics {
            let _ = writeln!(
                m,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} → {} | {} | {} | {} | {} |",
                v.metric,
                f(v.baseline.p50),
                f(v.current.p50),
                s(v.p50_shift),
                f(v.baseline.p95),
                f(v.current.p95),
                s(v.p95_shift),
                f(v.baseline.max),
                f(v.current.max),
                s(v.max_shift),
                v.worst_runs_baseline,
                v.worst_runs_current,
                v.wilcoxon
                    .map_or_else(|| "–".into(), |t| format!("{:.2e}", t.p_value)),
                v.mann_whitney
                    .map_or_else(|| "–".into(), |t| format!("{:.2e}", t.p_value)),
                v.kolmogorov_smirnov
                    .map_or_else(|| "–".into(), |t| format!("{:.3}", t.statistic)),
                if v.regressed { "**regressed**" } else { "ok" }
            );
        }
        m
    }
}
