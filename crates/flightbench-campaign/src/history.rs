//! `campaign history DIR…`: the nightly campaigns side by side — per night the failure rate,
//! the divergence rate and the p50/p95 of every verdict metric (a run that did not complete
//! counts as the worst value, as in [`super::compare`]) — with each night judged against the
//! night before it by the campaign verdict; the nights whose verdict is a regression are
//! marked. Written as `history.json` data and a self-contained `history.html` page.

use super::compare::{compare, oriented, Verdict};
use super::directory::CampaignDir;
use super::metric::Metric;
use super::record::{RunRecord, RunStatus};
use super::report::{label, num, page};
use super::stats::quantile_sorted;
use super::CampaignError;
use serde::Serialize;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};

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
        super::output::pretty_json(self)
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

    /// The page: the failure rate and each metric's p50/p95 night by night, regression nights
    /// marked in red.
    pub fn to_html(&self) -> String {
        let labels: Vec<&str> = self.nights.iter().map(|n| n.label.as_str()).collect();
        let marks: Vec<Value> = self
            .nights
            .iter()
            .filter(|n| n.regression == Some(true))
            .map(|n| json!({"xAxis": n.label, "label": {"formatter": "regression", "fontSize": 10, "color": "#c62828"},
                            "lineStyle": {"color": "#c62828", "type": "solid", "width": 2}}))
            .collect();
        let chart = |id: String, title: &str, yname: &str, series: Vec<(String, Vec<Value>)>| {
            let s: Vec<Value> = series
                .into_iter()
                .enumerate()
                .map(|(i, (name, data))| {
                    let mut v = json!({"name": name, "type": "line", "data": data, "symbolSize": 7,
                                       "connectNulls": false});
                    if i == 0 {
                        v["markLine"] = json!({"symbol": "none", "silent": true, "data": marks});
                    }
                    v
                })
                .collect();
            json!({"id": id, "kind": "history", "option": {
                "animation": false,
                "title": {"text": title, "subtext": "red lines: nights whose verdict against the night before is a regression; a gap: the percentile is the worst value (runs diverged)", "left": "center", "textStyle": {"fontSize": 13}, "subtextStyle": {"fontSize": 10}},
                "tooltip": {"trigger": "axis", "confine": true},
                "legend": {"bottom": 0},
                "grid": {"left": 70, "right": 40, "top": 62, "bottom": 60},
                "xAxis": {"type": "category", "data": labels, "name": "night", "nameLocation": "middle", "nameGap": 28, "axisLabel": {"fontSize": 10}},
                "yAxis": {"type": "value", "name": yname, "nameLocation": "middle", "nameGap": 48, "scale": true},
                "series": s,
            }})
        };
        let pct = |f: &dyn Fn(&Night) -> f64| -> Vec<Value> {
            self.nights.iter().map(|n| num(100.0 * f(n))).collect()
        };
        let mut charts = vec![chart(
            "history-failure".into(),
            "Failure rate night by night",
            "runs [%]",
            vec![
                ("failed [%]".into(), pct(&|n| n.failure_rate)),
                ("diverged [%]".into(), pct(&|n| n.diverged_rate)),
            ],
        )];
        for (k, name) in self.metrics.iter().enumerate() {
            let get = |p95: bool| -> Vec<Value> {
                self.nights
                    .iter()
                    .map(|n| {
                        n.metrics
                            .get(name)
                            .and_then(|q| if p95 { q.p95 } else { q.p50 })
                            .map_or(Value::Null, num)
                    })
                    .collect()
            };
            charts.push(chart(
                format!("history-{k}"),
                &format!("{name}: p50 and p95"),
                &label(name),
                vec![("p50".into(), get(false)), ("p95".into(), get(true))],
            ));
        }
        let mut body = String::from("<h1>Campaign history</h1><section id=history-summary>");
        let reg = self.regressions();
        let _ = write!(
            body,
            "<p class=\"verdict {}\">{} nights; {} marked as a regression{}.</p><p class=note><span id=render-status>charts not rendered (script disabled)</span></p>",
            if reg.is_empty() { "ok" } else { "fail" },
            self.nights.len(),
            reg.len(),
            if reg.is_empty() {
                String::new()
            } else {
                format!(
                    ": {}",
                    reg.iter()
                        .map(|n| super::report::esc(&n.label))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            }
        );
        body.push_str("</section><section id=history-charts><div class=grid>");
        for c in &charts {
            let _ = write!(
                body,
                "<div class=chart id=\"{}\"></div>",
                c["id"].as_str().unwrap_or("")
            );
        }
        body.push_str("</div></section>");
        page(
            "Campaign history",
            &body,
            Value::Array(charts),
            "flightbench campaign rerun",
        )
    }
}

/// Write `history.html` (and `history.json` beside it) for `dirs` to `out`.
pub fn write_history(dirs: &[PathBuf], out: &Path) -> Result<History, CampaignError> {
    let h = history(dirs)?;
    super::output::write_atomic(out, h.to_html().as_bytes())?;
    super::output::write_atomic(&out.with_extension("json"), h.to_json().as_bytes())?;
    Ok(h)
}
