//! The files a campaign directory owns, named once. The clobber guard ([`crate::clobber`])
//! protects every one of them from a user-named output, whatever `--force` says; the campaign
//! crate writes and reads them by these names.

/// The manifest: spec, hash, state, shard, timing.
pub const MANIFEST: &str = "manifest.json";
/// The append-only journal, one line per finished run.
pub const JOURNAL: &str = "runs.jsonl";
/// Every run's metrics as a table.
pub const RUNS_CSV: &str = "runs.csv";
/// Statistics, taxonomy, sensitivity.
pub const SUMMARY: &str = "summary.json";
/// The self-contained HTML report.
pub const REPORT: &str = "report.html";
/// The decimated traces of every run (the trace store).
pub const TRACES: &str = "traces.bin";
/// The verdict against a baseline.
pub const VERDICT: &str = "verdict.json";
/// The lock held by the process running the campaign.
pub const LOCK: &str = ".lock";
/// The retained runs' MCAP files and scenarios.
pub const RETAINED_DIR: &str = "mcap";

/// Every file of a campaign directory (beside [`RETAINED_DIR`], protected as a whole).
pub const OWNED: [&str; 8] = [
    MANIFEST, JOURNAL, RUNS_CSV, SUMMARY, REPORT, TRACES, VERDICT, LOCK,
];

/// The files a campaign replaces whole through the output rule (their stale temporaries are
/// removed on resume).
pub const REPLACED_WHOLE: [&str; 6] = [MANIFEST, RUNS_CSV, SUMMARY, REPORT, TRACES, VERDICT];
