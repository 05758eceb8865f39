//! The parallel campaign runner: one simulation per core (rayon), results streamed to the
//! journal as they finish, resume of an interrupted campaign, extension N → M, shards.

use super::output::{
    self, peak_rss_mb, read_journal, write_atomic, write_atomic_with, Journal, Manifest, Shard,
    Timing, REPORT, RUNS_CSV, SUMMARY,
};
use super::record::{csv_header, csv_row, run_one, RunRecord};
use super::retain::Retainer;
use super::spec::{Campaign, Retention};
use super::summary::{select_retained, Summary};
use super::CampaignError;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// How to run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
    /// The shard (default: all runs).
    pub shard: Option<Shard>,
    /// Continue an existing directory of the same campaign.
    pub resume: bool,
    /// Stop dispatching after this many new runs were recorded, leaving the campaign
    /// unfinished as an interruption would (for tests of resume).
    pub stop_after: Option<u64>,
}

/// Receives progress (the CLI shows a bar on a terminal, plain lines otherwise).
pub trait Progress {
    /// `total` runs in this shard, `already` of them recorded before.
    fn start(&mut self, total: u64, already: u64);
    /// `done` recorded so far (including `already`), `failed` of them not passed.
    fn update(&mut self, done: u64, failed: u64);
    fn finish(&mut self, done: u64, failed: u64);
}

/// No progress output.
pub struct NoProgress;

impl Progress for NoProgress {
    fn start(&mut self, _: u64, _: u64) {}
    fn update(&mut self, _: u64, _: u64) {}
    fn finish(&mut self, _: u64, _: u64) {}
}

/// The result of [`run_campaign`].
#[derive(Debug, Clone)]
pub struct Outcome {
    pub dir: PathBuf,
    pub summary: Summary,
    /// Every run of the shard is recorded.
    pub complete: bool,
    pub timing: Timing,
    pub retained: Vec<PathBuf>,
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> CampaignError {
    CampaignError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// A fresh manifest for a campaign directory.
pub fn new_manifest(campaign: &Campaign, shard: Shard) -> Manifest {
    Manifest {
        format: 1,
        name: campaign.spec.name.clone(),
        spec_source: campaign.source.clone(),
        spec_hash: campaign.hash.clone(),
        spec: campaign.spec.clone(),
        spec_toml: campaign.spec_toml.clone(),
        base_scenario_toml: campaign.base.resolved_toml.clone(),
        base_scenario_source: campaign.base.source.clone(),
        crate_version: env!("CARGO_PKG_VERSION").to_string(),
        git_revision: output::git_revision(),
        shard,
        state: "running".into(),
        merged_from: Vec::new(),
        timing: None,
    }
}

/// Write `runs.csv`, `summary.json` and `report.html` for the records (sorted by index).
pub fn write_tables(
    campaign_spec: &super::spec::CampaignSpec,
    hash: &str,
    spec_source: &str,
    dir: &Path,
    records: &[RunRecord],
) -> Result<Summary, CampaignError> {
    let targets: Vec<_> = campaign_spec.dispersions.iter().map(|d| d.target).collect();
    write_atomic_with(&dir.join(RUNS_CSV), |w| {
        writeln!(w, "{}", csv_header(&targets))?;
        for r in records {
            writeln!(w, "{}", csv_row(r))?;
        }
        Ok(())
    })?;
    let summary = Summary::compute(campaign_spec, hash, spec_source, records);
    write_atomic(&dir.join(SUMMARY), summary.to_json().as_bytes())?;
    let html = super::report::render(campaign_spec, &summary, records);
    write_atomic(&dir.join(REPORT), html.as_bytes())?;
    Ok(summary)
}

/// Run (or resume, or extend) a campaign into `out`.
pub fn run_campaign(
    campaign: &Campaign,
    out: &Path,
    opts: &RunOptions,
    progress: &mut dyn Progress,
    retainer: &dyn Retainer,
) -> Result<Outcome, CampaignError> {
    let shard = opts.shard.unwrap_or(Shard::ALL);
    output::create_out_dir(out)?;
    let mut manifest = new_manifest(campaign, shard);
    match Manifest::read(out) {
        Ok(old) => {
            if !opts.resume {
                return Err(CampaignError::OutputExists {
                    dir: out.display().to_string(),
                });
            }
            check_resumable(&old, &manifest, out)?;
        }
        Err(CampaignError::Io { .. }) if !out.join(output::MANIFEST).exists() => {
            if out.join(output::JOURNAL).exists() {
                return Err(CampaignError::OutputExists {
                    dir: out.display().to_string(),
                });
            }
        }
        Err(e) => return Err(e),
    }
    output::remove_stale_temporaries(out)?;
    manifest.write(out)?;

    let runs = campaign.spec.runs;
    let recorded = read_journal(out, true)?;
    if let Some(r) = recorded
        .iter()
        .find(|r| r.index >= runs || !shard.contains(r.index))
    {
        return Err(CampaignError::Corrupt {
            path: out.join(output::JOURNAL).display().to_string(),
            line: 0,
            message: format!(
                "run {} does not belong to shard {shard} of {runs} runs (use the original \
                 --runs/--shard or another --out)",
                r.index
            ),
        });
    }
    let done: std::collections::BTreeSet<u64> = recorded.iter().map(|r| r.index).collect();
    let todo: Vec<u64> = (0..runs)
        .filter(|i| shard.contains(*i) && !done.contains(i))
        .collect();
    let total = done.len() as u64 + todo.len() as u64;
    let already_failed = recorded.iter().filter(|r| !r.passed).count() as u64;
    drop(recorded);

    let threads = opts
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| io_err(out, e))?;
    let retain_all = campaign.spec.retention == Retention::All;
    let retained_dir = out.join(output::RETAINED_DIR);
    let mut journal = Journal::open(out)?;
    progress.start(total, done.len() as u64);
    let start = Instant::now();
    let cancel = AtomicBool::new(false);
    let mut executed = 0u64;
    let mut failed = already_failed;
    let mut sim_wall_s = 0.0;
    let mut first_error: Option<CampaignError> = None;
    std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::channel::<Result<RunRecord, CampaignError>>();
        let cancel = &cancel;
        let todo = &todo;
        let pool = &pool;
        let retained_dir = &retained_dir;
        scope.spawn(move || {
            use rayon::prelude::*;
            pool.install(|| {
                todo.par_iter().with_max_len(1).for_each_with(tx, |tx, &i| {
                    if cancel.load(Ordering::Relaxed) {
                        return;
                    }
                    let rec = if retain_all {
                        super::retain::record_run(campaign, i, retained_dir, retainer)
                            .map(|(r, _)| r)
                    } else {
                        Ok(run_one(campaign, i, &mut []).0)
                    };
                    let _ = tx.send(rec);
                });
            });
        });
        for msg in rx {
            match msg {
                Ok(rec) => {
                    if first_error.is_some() {
                        continue;
                    }
                    if let Err(e) = journal.append(&rec) {
                        first_error = Some(e);
                        cancel.store(true, Ordering::Relaxed);
                        continue;
                    }
                    executed += 1;
                    sim_wall_s += rec.wall_s;
                    if !rec.passed {
                        failed += 1;
                    }
                    progress.update(done.len() as u64 + executed, failed);
                    if opts.stop_after.is_some_and(|k| executed >= k) {
                        cancel.store(true, Ordering::Relaxed);
                    }
                }
                Err(e) => {
                    if first_error.is_none() {
                        first_error = Some(e);
                    }
                    cancel.store(true, Ordering::Relaxed);
                }
            }
        }
    });
    journal.sync()?;
    if let Some(e) = first_error {
        return Err(e);
    }
    let wall_s = start.elapsed().as_secs_f64();
    let records = read_journal(out, false)?;
    let complete = records.len() as u64 == total;
    progress.finish(records.len() as u64, failed);
    let tables_start = Instant::now();
    let summary = write_tables(
        &campaign.spec,
        &campaign.hash,
        &campaign.source,
        out,
        &records,
    )?;
    let tables_wall_s = tables_start.elapsed().as_secs_f64();
    let retain_start = Instant::now();
    let retained = if complete && !retain_all {
        let sel = select_retained(&records, &campaign.spec.retention);
        super::retain::prune(&retained_dir, &sel)?;
        pool.install(|| super::retain::retain_runs(campaign, out, &records, &sel, retainer))?
    } else {
        Vec::new()
    };
    let timing = Timing {
        runs_executed: executed,
        threads,
        wall_s,
        runs_per_s: if wall_s > 0.0 {
            executed as f64 / wall_s
        } else {
            0.0
        },
        sim_wall_s,
        peak_rss_mb: peak_rss_mb(),
        tables_wall_s,
        retain_wall_s: retain_start.elapsed().as_secs_f64(),
    };
    manifest.state = if complete { "complete" } else { "running" }.into();
    manifest.timing = Some(timing);
    manifest.write(out)?;
    Ok(Outcome {
        dir: out.to_path_buf(),
        summary,
        complete,
        timing,
        retained,
    })
}

/// A directory may be resumed by the same campaign (hash), shard, version and revision; its
/// run count may only grow.
fn check_resumable(old: &Manifest, new: &Manifest, dir: &Path) -> Result<(), CampaignError> {
    let d = dir.display().to_string();
    if old.spec_hash != new.spec_hash {
        return Err(CampaignError::HashMismatch {
            dir: d,
            expected: new.spec_hash.clone(),
            found: old.spec_hash.clone(),
        });
    }
    if old.shard != new.shard {
        return Err(CampaignError::Resume {
            dir: d,
            reason: format!("it holds shard {}, not {}", old.shard, new.shard),
        });
    }
    if new.spec.runs < old.spec.runs {
        return Err(CampaignError::Resume {
            dir: d,
            reason: format!(
                "it holds a campaign of {} runs; a resume may extend it, not shrink it to {}",
                old.spec.runs, new.spec.runs
            ),
        });
    }
    if old.crate_version != new.crate_version || old.git_revision != new.git_revision {
        return Err(CampaignError::Resume {
            dir: d,
            reason: format!(
                "it was produced by flightbench {} ({}), this is {} ({}): results would mix builds",
                old.crate_version, old.git_revision, new.crate_version, new.git_revision
            ),
        });
    }
    Ok(())
}
