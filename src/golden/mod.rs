//! Golden-trace regression: a run compared with its checked-in golden files, signal by signal
//! and metric by metric, with a readable report when something moved and a bless workflow
//! when the change is intended.
//!
//! * [`tolerance`] — bands (absolute, relative, time window) per path pattern; metric tolerances.
//! * [`compare`] — the comparison on the golden time grid, linear in trace length.
//! * [`file`] — the golden TOML (header, metrics, tolerance rules) and the decimated MCAP trace.
//! * [`report`] — `report.md`, SVG overlays (golden, actual, band) and the one-paragraph summary.
//! * [`workflow`] — record a run (through the one scenario runner, logging to an in-memory
//!   MCAP), check it, bless it.
//!
//! The golden module never steps the dynamics itself: a recording is a normal scenario run
//! whose MCAP output is read back, so golden and actual signals carry the same message paths
//! as every other file of the bench.

pub mod compare;
pub mod file;
pub mod report;
pub mod tolerance;
pub mod workflow;

pub use compare::Comparison;
pub use workflow::{
    bless, check, check_and_report, record, write_golden, BlessSummary, CheckOptions, Outcome,
    Recording,
};

use std::path::{Path, PathBuf};

/// The environment variable that turns `cargo test`'s golden checks into blessing.
pub const BLESS_ENV: &str = "FLIGHTBENCH_BLESS";

/// A golden-file problem; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum GoldenError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    #[error(transparent)]
    Scenario(#[from] crate::sim::scenario::ScenarioError),
    #[error(transparent)]
    Telemetry(#[from] crate::telemetry::TelemetryError),
    #[error("{path}: writing the golden trace failed: {source}")]
    Write {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error("no golden for scenario `{scenario}`: {path} does not exist (create it with `flightbench golden bless {scenario}`)")]
    Missing { scenario: String, path: PathBuf },
    #[error("blessing is refused when `CI` is set: golden files change only by a reviewed commit")]
    BlessRefused,
}

impl GoldenError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// The repository's golden directory (`golden/` beside `Cargo.toml`).
pub fn default_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("golden")
}

/// Where diff reports go: `$CARGO_TARGET_DIR/golden-diff`, else `target/golden-diff`.
pub fn diff_root() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map_or_else(|| PathBuf::from("target"), PathBuf::from)
        .join("golden-diff")
}

/// Is `CI` set (to anything but empty, `0` or `false`)?
pub fn in_ci() -> bool {
    std::env::var("CI")
        .is_ok_and(|v| !(v.is_empty() || v == "0" || v.eq_ignore_ascii_case("false")))
}

/// Is blessing requested through [`BLESS_ENV`]?
pub fn bless_requested() -> bool {
    std::env::var(BLESS_ENV)
        .is_ok_and(|v| !(v.is_empty() || v == "0" || v.eq_ignore_ascii_case("false")))
}
