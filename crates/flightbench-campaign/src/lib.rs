//! Monte Carlo campaigns: many runs of one scenario, each with its own dispersion of the
//! uncertain parameters, summarised into statistics, a report and a verdict against a
//! baseline.
//!
//! A campaign run *is* a single run with a dispersion applied: run `i` draws its parameters
//! from the random stream (campaign seed, `i`) ([`seed`]), writes them into the typed fields
//! of the base [`ScenarioSpec`](flightbench_core::sim::scenario::ScenarioSpec) ([`dispersion`]) and flies
//! it with [`flightbench_core::sim::runner::run`], the same path as `flightbench run`. Its record
//! is therefore a pure function of (spec, `i`): bit-identical whatever the thread count, shard
//! split or execution order, and `campaign rerun` reproduces it exactly.
//!
//! ```no_run
//! use flightbench_campaign::{runner, Campaign, JsonRetainer};
//! let campaign = Campaign::default_nightly()?.with_runs(40)?;
//! let out = std::path::Path::new("campaign-out");
//! let opts = runner::RunOptions { threads: Some(2), ..Default::default() };
//! let outcome = runner::run_campaign(&campaign, out, &opts, &mut runner::NoProgress, &JsonRetainer)?;
//! println!("{} of {} runs passed", outcome.summary.passed, outcome.summary.runs);
//! # Ok::<(), flightbench_campaign::CampaignError>(())
//! ```
//!
//! Output directory: `manifest.json` (spec, hash, version, git revision, shard, timing),
//! `runs.jsonl` (append-only journal, one line per finished run), `runs.csv`, `summary.json`
//! (with the failure [`taxonomy`] and the [`sensitivity`] ranking), `traces.bin` (every run's
//! decimated trace, [`traces`]), `report.html` ([`report`]), `verdict.json` against a baseline
//! ([`compare`]), and `mcap/` with the retained runs ([`retain`]). [`history`] sets nights side
//! by side.

pub mod compare;
pub mod directory;
pub mod dispersion;
pub mod history;
pub mod lock;
pub mod merge;
pub mod metric;
pub mod output;
pub mod plot;
pub mod record;
pub mod report;
pub mod retain;
pub mod runner;
pub mod search;
pub mod seed;
pub mod sensitivity;
pub mod spec;
pub mod stats;
pub mod summary;
pub mod taxonomy;
pub mod traces;

pub use dispersion::{Dispersion, Distribution, Target};
pub use metric::Metric;
pub use output::Shard;
pub use record::{RunRecord, RunStatus};
pub use retain::{JsonRetainer, McapRetainer, Retainer};
pub use spec::{Campaign, CampaignSpec, BUILTIN_SPECS, DEFAULT_SPEC_TOML};
pub use summary::Summary;

use flightbench_core::config::ConfigError;
use flightbench_core::sim::scenario::ScenarioError;

/// A campaign problem. [`CampaignError::is_usage`] separates bad input (exit 2) from failures.
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    #[error("{path}: line {line}: {message}")]
    Corrupt {
        path: String,
        line: usize,
        message: String,
    },
    #[error(
        "{dir}: already holds a campaign; pass --resume to continue it or choose another --out"
    )]
    OutputExists { dir: String },
    #[error("{dir}: spec hash {found} differs from {expected}: not the same campaign")]
    HashMismatch {
        dir: String,
        expected: String,
        found: String,
    },
    #[error("{dir}: cannot resume: {reason}")]
    Resume { dir: String, reason: String },
    #[error("shard `{value}`: {reason}")]
    Shard { value: String, reason: String },
    #[error("merge refused: {reason}")]
    Merge { reason: String },
    #[error("run {index} did not reproduce its recorded result (non-deterministic build?)")]
    NotReproducible { index: u64 },
    #[error("{message}")]
    Usage { message: String },
    #[error(
        "{dir}: in use by another process ({holder}); wait for it to finish, or choose another \
         directory"
    )]
    Locked { dir: String, holder: String },
    /// A signal stopped the command at a safe point; `what` says what is kept and how to go on.
    #[error("stopped by {}: {what}", flightbench_io::signals::Interrupt::name(*signal))]
    Interrupted { signal: i32, what: String },
}

/// An I/O failure on `path`, as every campaign module reports it.
pub(crate) fn io_err(path: &std::path::Path, e: impl std::fmt::Display) -> CampaignError {
    CampaignError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

impl CampaignError {
    /// Bad input (spec, arguments, mismatched directories): exit code 2.
    pub fn is_usage(&self) -> bool {
        !matches!(
            self,
            CampaignError::Io { .. }
                | CampaignError::NotReproducible { .. }
                | CampaignError::Interrupted { .. }
        )
    }
}
