//! Every metric has one spelling: the campaign's metric names (criteria, summary statistics,
//! report labels), the running values of the `/metrics` topic, a campaign's `summary.json` and
//! the golden files all take their names from `flightbench_core::metrics::catalog`; the
//! former spelling `rmse_ps_dps` still reads everywhere as the same metric.

use crate::common::campaign as common;

use common::*;
use flightbench::campaign::metric::{Metric, SAT_FIELDS, SCALAR_METRICS};
use flightbench::campaign::Campaign;
use flightbench::golden::file::GoldenMetrics;
use flightbench::metrics::catalog;
use flightbench::metrics::MetricReport;
use flightbench::registry::{signals_of, Topic};
use std::collections::BTreeSet;
use std::path::Path;

fn catalog_names() -> BTreeSet<String> {
    catalog::all_names().into_iter().collect()
}

/// Every name a file or table uses must be the catalog's spelling.
fn assert_catalog_spelling<'a>(place: &str, names: impl IntoIterator<Item = &'a str>) {
    let all = catalog_names();
    for n in names {
        assert!(
            all.contains(n),
            "{place}: `{n}` is not a catalog metric name{}",
            catalog::current_name(n)
                .map(|c| format!(" (former spelling of `{c}`)"))
                .unwrap_or_default()
        );
    }
}

#[test]
fn the_campaign_table_is_the_catalog() {
    let names: Vec<&str> = SCALAR_METRICS.iter().map(|(_, n)| *n).collect();
    let want: Vec<&str> = catalog::SCALARS.iter().map(|m| m.name).collect();
    assert_eq!(names, want);
    let sat: Vec<&str> = SAT_FIELDS.iter().map(|(_, n)| *n).collect();
    let want: Vec<&str> = catalog::SATURATION.iter().map(|m| m.name).collect();
    assert_eq!(sat, want);
    let all: BTreeSet<String> = Metric::all().iter().map(Metric::name).collect();
    assert_eq!(all, catalog_names());
    // Criteria written with the former spelling name the same metric.
    assert_eq!(
        "rmse_ps_dps".parse::<Metric>().unwrap(),
        "rmse_ps_deg_s".parse::<Metric>().unwrap()
    );
}

#[test]
fn the_metrics_topic_uses_catalog_names_and_units() {
    let mut scalars = 0;
    for s in signals_of(Topic::Metrics) {
        match s.field.strip_prefix("{a}.") {
            None => {
                let m = catalog::scalar(s.field)
                    .unwrap_or_else(|| panic!("/metrics.{} is not a catalog metric name", s.field));
                assert_eq!(s.unit, m.unit, "/metrics.{}", s.field);
                scalars += 1;
            }
            // The running saturation state: the catalog's statistics, the live flags, and the
            // running episode count (`episodes`, the schema's name for `sat_episodes`, kept
            // because renaming a schema field changes every recorded trace).
            Some(field) => assert!(
                catalog::saturation(field).is_some()
                    || ["at_magnitude_limit", "at_rate_limit", "episodes"].contains(&field),
                "/metrics.{{a}}.{field} is neither a catalog statistic nor a live flag"
            ),
        }
    }
    assert!(
        scalars >= 10,
        "the /metrics topic has {scalars} scalar metrics"
    );
}

#[test]
fn a_campaign_summary_names_metrics_as_the_catalog_does() {
    // A criterion in the former spelling is still accepted.
    let spec = short_spec_toml(3, "")
        .replacen(
            "set = [\"duration_s=8.0\"]",
            "set = [\"duration_s=1.0\"]",
            1,
        )
        .replacen(
            "pass = [\"rmse_deg < 1.5\"",
            "pass = [\"rmse_ps_dps < 3\", \"rmse_deg < 1.5\"",
            1,
        );
    assert!(spec.contains("rmse_ps_dps < 3"));
    let campaign = Campaign::from_toml_str("names.toml", &spec, None).unwrap();
    let dir = fresh_dir("metric-names/campaign");
    run_into(&campaign, &dir, 1);
    let summary: serde_json::Value = serde_json::from_str(&read(&dir, "summary.json")).unwrap();
    let keys: Vec<&str> = summary["metrics"]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    assert_catalog_spelling("summary.json metrics", keys.iter().copied());
    assert_eq!(
        keys.iter().map(|k| k.to_string()).collect::<BTreeSet<_>>(),
        catalog_names()
    );
    let criteria = summary["criteria"].to_string();
    assert!(
        criteria.contains("rmse_ps_deg_s") && !criteria.contains("rmse_ps_dps"),
        "{criteria}"
    );
    // Run records name the metrics as the report serialises them.
    let runs = read(&dir, "runs.jsonl");
    assert!(runs.contains("\"rmse_ps_deg_s\"") && !runs.contains("rmse_ps_dps"));
}

#[test]
fn golden_files_use_catalog_names() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("golden");
    let mut files = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let g = GoldenMetrics::load(&p).unwrap();
        let names: BTreeSet<String> = g.metrics.keys().cloned().collect();
        assert_catalog_spelling(&p.display().to_string(), names.iter().map(String::as_str));
        assert_eq!(names, catalog_names(), "{}", p.display());
        // The file's text itself carries the current spelling.
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(!text.contains("rmse_ps_dps"), "{}", p.display());
        files += 1;
    }
    assert!(files >= 16, "{files} golden files");
}

#[test]
fn files_written_with_the_former_spelling_still_read() {
    // A golden blessed before the rename.
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("golden/aoa-cea1.toml"))
            .unwrap()
            .replace("rmse_ps_deg_s", "rmse_ps_dps");
    let old = GoldenMetrics::parse("old.toml", &text).unwrap();
    assert!(old.metrics.contains_key("rmse_ps_deg_s") && !old.metrics.contains_key("rmse_ps_dps"));
    // Both spellings at once is an error naming the field.
    let both = text.replacen("rmse_ps_dps = ", "rmse_ps_deg_s = 1.0\nrmse_ps_dps = ", 1);
    let e = GoldenMetrics::parse("both.toml", &both)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("both.toml") && e.contains("metrics.rmse_ps_dps"),
        "{e}"
    );

    // A run record's report written before the rename.
    let mut json = serde_json::to_value(report()).unwrap();
    let o = json.as_object_mut().unwrap();
    let v = o.remove("rmse_ps_deg_s").unwrap();
    o.insert("rmse_ps_dps".into(), v);
    let r: MetricReport = serde_json::from_value(json).unwrap();
    assert_eq!(r.rmse_ps_deg_s.to_bits(), report().rmse_ps_deg_s.to_bits());
}

fn report() -> MetricReport {
    let mut m = flightbench::metrics::Metrics::new(0.01, [1.0; 7], [1.0; 7]).unwrap();
    let s = flightbench::metrics::MetricSample {
        ps_rad_s: 0.1,
        ..Default::default()
    };
    m.push(&s).unwrap();
    m.finish().unwrap()
}
