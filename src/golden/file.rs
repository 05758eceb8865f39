//! Golden files of one scenario in `golden/`:
//!
//! * `<scenario>.toml` — header (scenario, crate version, configuration hash, status), every
//!   metric of the run, and the file's own tolerance rules; plain text so a reviewer sees a
//!   metric change in the diff. A metric that was never reached is written `"never"`.
//! * `<scenario>.mcap` — the run's flightbench topics (plus `/tf` and `/log`, so golden and
//!   actual open side by side in Foxglove) decimated to every [`TRACE_EVERY_STEPS`]-th
//!   integration step, with the run's provenance metadata and attachments.

use super::tolerance::{self, ToleranceRules};
use super::GoldenError;
use crate::config::ConfigError;
use crate::metrics::MetricReport;
use crate::telemetry::read::McapFile;
use crate::telemetry::topics;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};

/// The golden trace keeps every 20th step: 10 Hz at the 5 ms step of the built-in scenarios.
pub const TRACE_EVERY_STEPS: u64 = 20;

/// What the metric value `"never"` stands for (a `None` time).
pub const NEVER: &str = "never";

/// The `[golden]` header of a golden TOML file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoldenHeader {
    pub scenario: String,
    /// Crate version that blessed the file.
    pub crate_version: String,
    /// SHA-256 of the scenario's full configuration (resolved scenario + airframe documents).
    pub config_sha256: String,
    /// `ok` or the divergence reason.
    pub status: String,
    /// Completed integration steps.
    pub steps: u64,
    /// The trace file beside this one.
    pub trace: String,
    /// Decimation of the trace (every n-th step) and its rate.
    pub trace_every_steps: u64,
    pub trace_rate_hz: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct GoldenDoc {
    golden: GoldenHeader,
    metrics: toml::Table,
    #[serde(default)]
    tolerances: ToleranceRules,
}

/// A golden metrics file in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct GoldenMetrics {
    pub header: GoldenHeader,
    /// Metric name (`rmse_deg`, `actuators.dr.sat_episodes`) → value (`None` = never).
    pub metrics: BTreeMap<String, Option<f64>>,
    pub tolerances: ToleranceRules,
}

/// `golden/<scenario>.toml` and `golden/<scenario>.mcap`.
pub fn paths(dir: &Path, scenario: &str) -> (PathBuf, PathBuf) {
    (
        dir.join(format!("{scenario}.toml")),
        dir.join(format!("{scenario}.mcap")),
    )
}

/// Every metric of a report by dotted name (`None` = never), in a stable order.
pub fn flatten_metrics(report: &MetricReport) -> BTreeMap<String, Option<f64>> {
    let mut out = BTreeMap::new();
    if let Ok(v) = serde_json::to_value(report) {
        flatten_json("", &v, &mut out);
    }
    out
}

fn flatten_json(prefix: &str, v: &serde_json::Value, out: &mut BTreeMap<String, Option<f64>>) {
    match v {
        serde_json::Value::Object(map) => {
            for (k, x) in map {
                let name = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten_json(&name, x, out);
            }
        }
        serde_json::Value::Null => {
            out.insert(prefix.to_string(), None);
        }
        serde_json::Value::Number(n) => {
            out.insert(prefix.to_string(), n.as_f64());
        }
        _ => {}
    }
}

fn metrics_table(metrics: &BTreeMap<String, Option<f64>>) -> toml::Table {
    let mut root = toml::Table::new();
    for (name, v) in metrics {
        let mut parts: Vec<&str> = name.split('.').collect();
        let leaf = parts.pop().unwrap_or_default();
        let mut t = &mut root;
        for p in parts {
            t = t
                .entry(p.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                .as_table_mut()
                .expect("metric names form a tree");
        }
        let value = match v {
            None => toml::Value::String(NEVER.to_string()),
            // Counts stay integers so the file reads naturally.
            Some(x) if name == "samples" || name.ends_with("sat_episodes") => {
                toml::Value::Integer(*x as i64)
            }
            Some(x) => toml::Value::Float(*x),
        };
        t.insert(leaf.to_string(), value);
    }
    root
}

fn read_metrics_table(
    file: &str,
    prefix: &str,
    t: &toml::Table,
    out: &mut BTreeMap<String, Option<f64>>,
) -> Result<(), ConfigError> {
    for (k, v) in t {
        let name = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        let bad = |value: String| ConfigError::Invalid {
            file: file.to_string(),
            field: format!("metrics.{name}"),
            value,
            reason: format!("a metric is a number or \"{NEVER}\""),
        };
        match v {
            toml::Value::Table(sub) => read_metrics_table(file, &name, sub, out)?,
            toml::Value::Float(x) => {
                out.insert(name, Some(*x));
            }
            toml::Value::Integer(i) => {
                out.insert(name, Some(*i as f64));
            }
            toml::Value::String(s) if s == NEVER => {
                out.insert(name, None);
            }
            other => return Err(bad(other.to_string())),
        }
    }
    Ok(())
}

impl GoldenMetrics {
    /// Parse a golden TOML file's text; errors name the file, line, field and value.
    pub fn parse(file: &str, text: &str) -> Result<Self, ConfigError> {
        let doc: GoldenDoc = crate::config::parse_toml(file, text)?;
        let mut metrics = BTreeMap::new();
        read_metrics_table(file, "", &doc.metrics, &mut metrics)?;
        tolerance::validate(&doc.tolerances).map_err(|(field, value, reason)| {
            ConfigError::Invalid {
                file: file.to_string(),
                field,
                value,
                reason,
            }
        })?;
        let v = crate::config::Validator::new(file);
        v.positive(
            "golden.trace_every_steps",
            doc.golden.trace_every_steps as f64,
        )?;
        v.positive("golden.trace_rate_hz", doc.golden.trace_rate_hz)?;
        Ok(Self {
            header: doc.golden,
            metrics,
            tolerances: doc.tolerances,
        })
    }

    /// Read `path`.
    pub fn load(path: &Path) -> Result<Self, GoldenError> {
        let text = std::fs::read_to_string(path).map_err(|e| GoldenError::io(path, e))?;
        Ok(Self::parse(&path.display().to_string(), &text)?)
    }

    /// The file's text: a header comment, then `[golden]`, `[metrics]`, and the rules.
    pub fn to_toml(&self) -> String {
        let doc = GoldenDoc {
            golden: self.header.clone(),
            metrics: metrics_table(&self.metrics),
            tolerances: self.tolerances.clone(),
        };
        let body = toml::to_string(&doc).unwrap_or_default();
        let mut text = format!(
            "# Golden metrics of scenario `{s}` (MODEL.md §9), with the trace `{s}.mcap` beside it.\n\
             # Written by `flightbench golden bless {s}`: do not edit [golden] or [metrics] by hand.\n\
             # Tolerances: the built-in defaults (README, \"Golden traces\") apply first; add rules\n\
             # below to override them, e.g.\n\
             #   [[tolerances.path]]\n\
             #   path = \"/control/estimator.theta2_hat*\"\n\
             #   abs = 1e-6\n\
             #   [[tolerances.metric]]\n\
             #   metric = \"ec_j\"\n\
             #   rel = 1e-4\n\
             # Blessing keeps these rules.\n\n",
            s = self.header.scenario
        );
        text.push_str(&body);
        text
    }
}

/// The golden trace: the run's MCAP reduced to the flightbench topics plus `/tf` and `/log`,
/// per-step topics decimated to every `every`-th message (and always the last one).
pub fn decimated_trace(run: &McapFile, every: u64) -> Result<Vec<u8>, GoldenError> {
    let registry = topics::all();
    let mcap_err = |source| GoldenError::Write {
        path: run.path.clone(),
        source,
    };
    let mut writer = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_level(19)
        .library(format!(
            "flightbench {} (golden trace)",
            env!("CARGO_PKG_VERSION")
        ))
        .create(Cursor::new(Vec::new()))
        .map_err(mcap_err)?;
    let mut keep: BTreeMap<u16, (u16, bool, u64, u64)> = BTreeMap::new();
    for (&id, ch) in &run.channels {
        let Some(schema) = run.schemas.get(&ch.schema_id) else {
            continue;
        };
        let ours = schema.name.starts_with("flightbench.");
        if !(ours || ch.topic == topics::TF || ch.topic == topics::LOG) {
            continue;
        }
        let every_step = registry.iter().any(|t| t.topic == ch.topic && t.every_step);
        let sid = writer
            .add_schema(&schema.name, &schema.encoding, &schema.data)
            .map_err(mcap_err)?;
        let cid = writer
            .add_channel(sid, &ch.topic, &ch.message_encoding, &BTreeMap::new())
            .map_err(mcap_err)?;
        let count = run.messages.iter().filter(|m| m.channel_id == id).count() as u64;
        keep.insert(id, (cid, every_step, count, 0));
    }
    for (name, metadata) in &run.metadata {
        writer
            .write_metadata(&mcap::records::Metadata {
                name: name.clone(),
                metadata: metadata.clone(),
            })
            .map_err(mcap_err)?;
    }
    for a in &run.attachments {
        writer
            .attach(&mcap::Attachment {
                log_time: a.log_time,
                create_time: 0,
                name: a.name.clone(),
                media_type: a.media_type.clone(),
                data: Cow::Borrowed(&a.data),
            })
            .map_err(mcap_err)?;
    }
    let mut sequences: BTreeMap<u16, u32> = BTreeMap::new();
    for m in &run.messages {
        let Some((cid, every_step, count, seen)) = keep.get_mut(&m.channel_id) else {
            continue;
        };
        let k = *seen;
        *seen += 1;
        if *every_step && k % every != 0 && k + 1 != *count {
            continue;
        }
        let seq = sequences.entry(*cid).or_insert(0);
        writer
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: *cid,
                    sequence: *seq,
                    log_time: m.log_time,
                    publish_time: m.publish_time,
                },
                &m.data,
            )
            .map_err(mcap_err)?;
        *seq += 1;
    }
    writer.finish().map_err(mcap_err)?;
    Ok(writer.into_inner().into_inner())
}
