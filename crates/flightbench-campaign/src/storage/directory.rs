//! One validation of a campaign directory, used by every command that reads one: `compare`,
//! `merge` (each shard), `rerun` from a directory, and `campaign run --resume`. A record that
//! one of them rejects is rejected by all, with the same message.
//!
//! Checked, read-only (a failed validation changes nothing on disk):
//! * the manifest parses and is self-consistent: the campaign rebuilt from it (spec, base
//!   scenario, airframe, tables) has the recorded spec hash;
//! * every journal line parses; only the very last may be torn (a run being written when the
//!   process died) — `--resume` cuts it off, every other command refuses it with that advice;
//! * every record belongs to the campaign: index below the run count and in the directory's
//!   shard, the campaign's seed, the spec's dispersed targets in spec order with finite values,
//!   finite metrics, and a pass flag that agrees with its status;
//! * an index recorded twice (overlapping resumes) carries the same result both times.

use crate::lock::DirLock;
use crate::output::{Manifest, JOURNAL, MANIFEST};
use crate::record::{non_finite_metric, RunRecord, RunStatus};
use crate::spec::Campaign;
use crate::{io_err, CampaignError};
use flightbench_core::sim::scenario::Scenario;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

/// The journal as read: records with their line numbers, and a torn last line if any.
#[derive(Debug, Clone)]
pub struct JournalScan<T = RunRecord> {
    /// `(line number, record)` in file order.
    pub records: Vec<(usize, T)>,
    /// The line number of a torn (incomplete, unparsable) last line.
    pub torn_line: Option<usize>,
    /// Bytes of the journal up to the torn line (the length to cut it to).
    pub good_len: u64,
}

impl<T> Default for JournalScan<T> {
    fn default() -> Self {
        Self {
            records: Vec::new(),
            torn_line: None,
            good_len: 0,
        }
    }
}

/// Read `dir/runs.jsonl` without changing it. A missing journal is an empty one.
pub(crate) fn scan_journal(dir: &Path) -> Result<JournalScan, CampaignError> {
    scan_lines(&dir.join(JOURNAL))
}

/// Read a JSON-lines journal of `T` (one complete line per entry) without changing it: only
/// the very last line may be torn (reported, not an error); a missing file is empty.
pub(crate) fn scan_lines<T: serde::de::DeserializeOwned>(
    path: &Path,
) -> Result<JournalScan<T>, CampaignError> {
    let file = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(JournalScan::default()),
        Err(e) => return Err(io_err(path, e)),
    };
    let mut reader = BufReader::new(file);
    let mut scan = JournalScan::default();
    let mut line_no = 0usize;
    let mut buf = Vec::new();
    loop {
        buf.clear();
        let n = reader
            .read_until(b'\n', &mut buf)
            .map_err(|e| io_err(path, e))?;
        if n == 0 {
            break;
        }
        line_no += 1;
        let complete = buf.ends_with(b"\n");
        let parsed = std::str::from_utf8(&buf)
            .map_err(|e| e.to_string())
            .and_then(|t| serde_json::from_str::<T>(t.trim_end()).map_err(|e| e.to_string()));
        match parsed {
            Ok(r) if complete => {
                scan.records.push((line_no, r));
                scan.good_len += n as u64;
            }
            parsed => {
                let is_last = reader.fill_buf().map(|b| b.is_empty()).unwrap_or(false);
                if !is_last || complete {
                    return Err(CampaignError::Corrupt {
                        path: path.display().to_string(),
                        line: line_no,
                        message: match parsed {
                            Err(e) => e,
                            Ok(_) => "incomplete line".into(),
                        },
                    });
                }
                scan.torn_line = Some(line_no);
                break;
            }
        }
    }
    Ok(scan)
}

/// Cut a torn last line off the journal (for `--resume`, after validation passed).
pub(crate) fn repair_torn_tail(dir: &Path, good_len: u64) -> Result<(), CampaignError> {
    cut_to(&dir.join(JOURNAL), good_len)
}

/// Cut the file at `path` to its first `good_len` bytes (a journal's torn last line) and sync.
pub(crate) fn cut_to(path: &Path, good_len: u64) -> Result<(), CampaignError> {
    let f = OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|e| io_err(path, e))?;
    f.set_len(good_len).map_err(|e| io_err(path, e))?;
    f.sync_all().map_err(|e| io_err(path, e))
}

/// Check the records (with their line numbers) against the campaign of `manifest`; returns
/// them sorted by index with identical duplicates removed.
pub(crate) fn check_records(
    manifest: &Manifest,
    dir: &Path,
    records: Vec<(usize, RunRecord)>,
) -> Result<Vec<RunRecord>, CampaignError> {
    let path = dir.join(JOURNAL).display().to_string();
    let runs = manifest.spec.runs;
    let shard = manifest.shard;
    let targets: Vec<_> = manifest.spec.dispersions.iter().map(|d| d.target).collect();
    let bad = |line: usize, message: String| CampaignError::Corrupt {
        path: path.clone(),
        line,
        message,
    };
    for (line, r) in &records {
        let i = r.index;
        if i >= runs {
            return Err(bad(
                *line,
                format!("run {i} lies outside the campaign's {runs} runs (indices 0..{runs})"),
            ));
        }
        if !shard.contains(i) {
            return Err(bad(
                *line,
                format!("run {i} does not belong to shard {shard} of this directory"),
            ));
        }
        if r.seed != manifest.spec.seed {
            return Err(bad(
                *line,
                format!(
                    "run {i} has seed {}, the campaign's seed is {} (records of another campaign)",
                    r.seed, manifest.spec.seed
                ),
            ));
        }
        let got: Vec<_> = r.values.iter().map(|(t, _)| *t).collect();
        if got != targets {
            return Err(bad(
                *line,
                format!(
                    "run {i} disperses [{}], the campaign disperses [{}] (records of another \
                     campaign)",
                    got.iter()
                        .map(|t| t.to_string())
                        .collect::<Vec<_>>()
                        .join(", "),
                    targets
                        .iter()
                        .map(|t| t.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
        if let Some((t, v)) = r.values.iter().find(|(_, v)| !v.is_finite()) {
            return Err(bad(
                *line,
                format!("run {i}: dispersed value {t} = {v} is not finite"),
            ));
        }
        if let Some((m, v)) = non_finite_metric(r) {
            return Err(bad(
                *line,
                format!("run {i}: metric {m} = {v} is not finite"),
            ));
        }
        if r.passed && r.status != RunStatus::Completed {
            return Err(bad(
                *line,
                format!(
                    "run {i} is marked passed but its status is `{}`",
                    r.status.word()
                ),
            ));
        }
    }
    let mut records = records;
    records.sort_by_key(|(_, r)| r.index);
    let mut out: Vec<RunRecord> = Vec::with_capacity(records.len());
    let mut prev_line = 0;
    for (line, r) in records {
        match out.last() {
            Some(prev) if prev.index == r.index => {
                if prev.metrics != r.metrics || prev.status != r.status || prev.values != r.values {
                    return Err(bad(
                        line,
                        format!(
                            "run {} recorded twice (lines {prev_line} and {line}) with different \
                             results (non-deterministic build or mixed campaigns)",
                            r.index
                        ),
                    ));
                }
            }
            _ => {
                prev_line = line;
                out.push(r);
            }
        }
    }
    Ok(out)
}

/// A campaign directory read and validated.
#[derive(Debug)]
pub struct CampaignDir {
    pub path: PathBuf,
    pub manifest: Manifest,
    /// The campaign rebuilt from the manifest (hash verified).
    pub campaign: Campaign,
    /// Sorted by index, duplicates removed.
    pub records: Vec<RunRecord>,
    /// A torn last line (line number, length of the good prefix), tolerated only by
    /// [`CampaignDir::open_for_resume`].
    pub torn: Option<(usize, u64)>,
    /// The lock held while the directory is read (shared) or resumed (exclusive).
    pub lock: Option<DirLock>,
}

impl CampaignDir {
    /// Open a directory named by the user for reading (compare, merge, rerun): a shared lock,
    /// then every check of this module; a torn last line is refused.
    pub fn open(dir: &Path) -> Result<Self, CampaignError> {
        let lock = DirLock::shared(dir)?;
        let me = Self::read(dir, lock)?;
        if let Some((line, _)) = me.torn {
            return Err(CampaignError::Corrupt {
                path: dir.join(JOURNAL).display().to_string(),
                line,
                message: "the last line is torn (the process writing it was killed); resume the \
                          campaign (`campaign run … --resume`) to cut it off and finish the run"
                    .into(),
            });
        }
        Ok(me)
    }

    /// Validate a directory this process holds the exclusive lock of, for a resume: a torn last
    /// line is reported in [`CampaignDir::torn`] (not yet cut off).
    pub fn open_for_resume(dir: &Path, lock: DirLock) -> Result<Self, CampaignError> {
        Self::read(dir, Some(lock))
    }

    pub(crate) fn read(dir: &Path, lock: Option<DirLock>) -> Result<Self, CampaignError> {
        let manifest = Manifest::open(dir)?;
        let campaign = Campaign::from_manifest(&manifest, dir)?;
        let scan = scan_journal(dir)?;
        let torn = scan.torn_line.map(|l| (l, scan.good_len));
        let records = check_records(&manifest, dir, scan.records)?;
        Ok(Self {
            path: dir.to_path_buf(),
            manifest,
            campaign,
            records,
            torn,
            lock,
        })
    }
}

/// Read and validate the journal of `dir` against its manifest: a torn last line (a run being
/// written when the process died) is dropped — and, with `repair`, cut off the file so
/// appending can continue; a corrupt line anywhere else is an error. Records come back sorted
/// by index; an index recorded twice must carry the same result.
pub fn read_journal(dir: &Path, repair: bool) -> Result<Vec<RunRecord>, CampaignError> {
    let scan = scan_journal(dir)?;
    if repair && scan.torn_line.is_some() {
        repair_torn_tail(dir, scan.good_len)?;
    }
    let manifest = Manifest::read(dir)?;
    check_records(&manifest, dir, scan.records)
}

impl Campaign {
    /// The campaign recorded in an output directory's manifest (for rerun, merge and resume
    /// from a directory): the effective spec and the resolved base scenario, checked against
    /// the recorded hash.
    pub fn from_manifest(m: &Manifest, dir: &Path) -> Result<Self, CampaignError> {
        let file = dir.join(MANIFEST).display().to_string();
        let mut base =
            Scenario::from_toml_str(&format!("{file} (base scenario)"), &m.base_scenario_toml)?;
        if !m.base_scenario_source.is_empty() {
            // Messages of a rebuilt run (e.g. an invalid dispersed scenario) name the scenario
            // as the original run did, so records compare equal.
            base.source = m.base_scenario_source.clone();
        }
        let c = Campaign::from_parts(
            &file,
            m.spec.clone(),
            m.spec_toml.clone(),
            m.spec_source.clone(),
            base,
        )?;
        if c.hash != m.spec_hash {
            return Err(CampaignError::HashMismatch {
                dir: dir.display().to_string(),
                expected: m.spec_hash.clone(),
                found: c.hash,
            });
        }
        Ok(c)
    }

    /// Load a campaign named on the command line: `default`, a spec file, or a campaign
    /// output directory (its manifest).
    pub fn open(what: &str) -> Result<Self, CampaignError> {
        if what == "default" {
            return Self::default_nightly();
        }
        let p = Path::new(what);
        if !p.exists() {
            if let Some(c) = Self::builtin(what) {
                return c;
            }
        }
        if p.is_dir() {
            let m = Manifest::open(p)?;
            return Self::from_manifest(&m, p);
        }
        Self::load(Some(p))
    }
}
