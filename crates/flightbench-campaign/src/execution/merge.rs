//! `campaign merge DIR… --out DIR`: shard directories of one campaign into one directory whose
//! `runs.csv` and `summary.json` equal those of an unsharded run.
//!
//! The shards must share the spec hash, the run count and the build, and together hold every
//! index 0..N exactly once; otherwise the error lists the offending directories, overlapping
//! indices or gaps.

use crate::directory::CampaignDir;
use crate::lock::DirLock;
use crate::output::{write_journal, Manifest, ManifestState, Shard, RETAINED_DIR};
use crate::record::RunRecord;
use crate::retain::{retain_runs, run_stem, Retainer};
use crate::runner::write_tables;
use crate::spec::Campaign;
use crate::summary::{select_retained, Summary};
use crate::traces::TraceSet;
use crate::{io_err, io_err_doing, CampaignError};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Compact list of indices: `3, 7-9, 12` (at most `limit` items, then `…`).
pub(crate) fn format_indices(v: &[u64], limit: usize) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < v.len() {
        let mut j = i;
        while j + 1 < v.len() && v[j + 1] == v[j] + 1 {
            j += 1;
        }
        parts.push(if i == j {
            v[i].to_string()
        } else {
            format!("{}-{}", v[i], v[j])
        });
        i = j + 1;
    }
    let n = parts.len();
    if n > limit {
        parts.truncate(limit);
        parts.push(format!("… ({} ranges in all)", n));
    }
    parts.join(", ")
}

/// A merged directory, as [`combine`] leaves it (the report is its caller's to write).
#[derive(Debug, Clone)]
pub struct Merged {
    /// The merged campaign's summary.
    pub summary: Summary,
    /// The merged manifest (shard `0/1`, `merged_from` naming the shards).
    pub manifest: Manifest,
    /// Every run, sorted by index.
    pub records: Vec<RunRecord>,
}

/// Merge shard directories into `out`: journal, tables, retained runs, traces and manifest.
/// The report is not written here ([`crate::merge_shards`] writes it right after).
pub fn combine(
    dirs: &[PathBuf],
    out: &Path,
    retainer: &dyn Retainer,
) -> Result<Merged, CampaignError> {
    let Some(first_dir) = dirs.first() else {
        return Err(CampaignError::Usage {
            message: "merge needs at least one shard directory".into(),
        });
    };
    // Every shard validated the one way ([`crate::directory`]) and share-locked while merged.
    let opened: Vec<CampaignDir> = dirs
        .iter()
        .map(|d| CampaignDir::open(d))
        .collect::<Result<_, _>>()?;
    let first = &opened[0].manifest;
    check_compatible(dirs, &opened)?;
    let (owner, records) = partition(dirs, &opened, first.spec.runs)?;
    if let Some(d) = dirs
        .iter()
        .find(|d| flightbench_io::clobber::same_path(d, out))
    {
        return Err(CampaignError::Usage {
            message: format!(
                "{}: --out is one of the merged directories ({}); choose a new directory",
                out.display(),
                d.display()
            ),
        });
    }
    crate::output::create_out_dir(out)?;
    let mut lock = DirLock::exclusive(out)?;
    if out.join(crate::output::MANIFEST).exists() || out.join(crate::output::JOURNAL).exists() {
        return Err(CampaignError::OutputExists {
            dir: out.display().to_string(),
        });
    }
    lock.claim()?;
    let shards = Shards {
        first,
        first_dir,
        dirs,
        owner: &owner,
    };
    let written = shards.write_merged(&records, out, retainer);
    if written.is_err() {
        // A failed merge (a full disk) leaves no half-merged directory: what it wrote goes, so
        // the same merge can simply be run again.
        for f in [
            crate::output::JOURNAL,
            crate::output::RUNS_CSV,
            crate::output::SUMMARY,
            crate::output::REPORT,
            crate::output::TRACES,
        ] {
            let _ = std::fs::remove_file(out.join(f));
        }
        let _ = std::fs::remove_dir_all(out.join(RETAINED_DIR));
        let _ = crate::output::remove_stale_temporaries(out);
    }
    drop(lock);
    let (summary, manifest) = written?;
    Ok(Merged {
        summary,
        manifest,
        records,
    })
}

/// The shards must share the spec hash, the run count and the build.
fn check_compatible(dirs: &[PathBuf], opened: &[CampaignDir]) -> Result<(), CampaignError> {
    let (first, first_dir) = (&opened[0].manifest, &dirs[0]);
    for (d, m) in dirs.iter().zip(opened.iter().map(|o| &o.manifest)).skip(1) {
        if m.spec_hash != first.spec_hash {
            return Err(CampaignError::HashMismatch {
                dir: d.display().to_string(),
                expected: format!("{} (from {})", first.spec_hash, first_dir.display()),
                found: m.spec_hash.clone(),
            });
        }
        if m.spec.runs != first.spec.runs {
            return Err(CampaignError::Merge {
                reason: format!(
                    "{} holds a campaign of {} runs, {} one of {}",
                    d.display(),
                    m.spec.runs,
                    first_dir.display(),
                    first.spec.runs
                ),
            });
        }
        if m.crate_version != first.crate_version || m.git_revision != first.git_revision {
            return Err(CampaignError::Merge {
                reason: format!(
                    "{} was produced by flightbench {} ({}), {} by {} ({})",
                    d.display(),
                    m.crate_version,
                    m.git_revision,
                    first_dir.display(),
                    first.crate_version,
                    first.git_revision
                ),
            });
        }
    }
    Ok(())
}

/// Which shard owns each run, and every run sorted by index; refused when a run is recorded
/// twice (overlap), lies outside the campaign, or is missing (gaps).
fn partition(
    dirs: &[PathBuf],
    opened: &[CampaignDir],
    runs: u64,
) -> Result<(BTreeMap<u64, usize>, Vec<RunRecord>), CampaignError> {
    let mut owner: BTreeMap<u64, usize> = BTreeMap::new();
    let mut overlaps: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
    let mut records = Vec::new();
    for (k, d) in opened.iter().enumerate() {
        for r in d.records.iter().cloned() {
            if let Some(&prev) = owner.get(&r.index) {
                overlaps
                    .entry(r.index)
                    .or_insert_with(|| vec![prev])
                    .push(k);
                continue;
            }
            owner.insert(r.index, k);
            records.push(r);
        }
    }
    if !overlaps.is_empty() {
        let idx: Vec<u64> = overlaps.keys().copied().collect();
        let mut which: Vec<usize> = overlaps.values().flatten().copied().collect();
        which.sort_unstable();
        which.dedup();
        return Err(CampaignError::Merge {
            reason: format!(
                "runs recorded in more than one directory (overlap): indices {} in {}",
                format_indices(&idx, 20),
                which
                    .iter()
                    .map(|k| dirs[*k].display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        });
    }
    let outside: Vec<u64> = owner.keys().copied().filter(|i| *i >= runs).collect();
    if !outside.is_empty() {
        return Err(CampaignError::Merge {
            reason: format!(
                "indices {} lie outside the campaign's {runs} runs",
                format_indices(&outside, 20)
            ),
        });
    }
    let gaps: Vec<u64> = (0..runs).filter(|i| !owner.contains_key(i)).collect();
    if !gaps.is_empty() {
        return Err(CampaignError::Merge {
            reason: format!(
                "{} of {runs} runs missing (gaps): indices {}",
                gaps.len(),
                format_indices(&gaps, 20)
            ),
        });
    }
    records.sort_by_key(|r| r.index);
    Ok((owner, records))
}

/// The validated shards being merged.
struct Shards<'a> {
    first: &'a Manifest,
    first_dir: &'a Path,
    dirs: &'a [PathBuf],
    /// Which shard owns each run.
    owner: &'a BTreeMap<u64, usize>,
}

impl Shards<'_> {
    /// Write the merged directory: journal, tables, retained runs, traces, and the manifest
    /// last.
    fn write_merged(
        &self,
        records: &[RunRecord],
        out: &Path,
        retainer: &dyn Retainer,
    ) -> Result<(Summary, Manifest), CampaignError> {
        let mut manifest = self.first.clone();
        manifest.shard = Shard::ALL;
        manifest.state = ManifestState::Complete;
        manifest.stopped_by = None;
        manifest.merged_from = self.dirs.iter().map(|d| d.display().to_string()).collect();
        manifest.timing = None;
        write_journal(out, records)?;
        let summary = write_tables(
            &manifest.spec,
            &manifest.spec_hash,
            &manifest.spec_source,
            out,
            records,
        )?;
        let selected = select_retained(records, &manifest.spec.retention);
        let missing = self.copy_retained(&selected, &out.join(RETAINED_DIR))?;
        if !missing.is_empty() {
            let campaign = Campaign::from_manifest(self.first, self.first_dir)?;
            retain_runs(&campaign, out, records, &missing, retainer, None)?;
        }
        if let Some(t) = self.traces()? {
            t.write(out)?;
        }
        manifest.write(out)?;
        Ok((summary, manifest))
    }

    /// Copy the retained files of the `selected` runs from the shards that own them into
    /// `rdir`; returns the runs no shard kept (to be flown again).
    fn copy_retained(&self, selected: &[u64], rdir: &Path) -> Result<Vec<u64>, CampaignError> {
        let mut missing = Vec::new();
        for i in selected {
            let Some(&k) = self.owner.get(i) else {
                continue;
            };
            let src = self.dirs[k].join(RETAINED_DIR);
            let stem = run_stem(*i);
            let mut copied = false;
            if let Ok(entries) = std::fs::read_dir(&src) {
                let mut names: Vec<PathBuf> = entries
                    .flatten()
                    .map(|e| e.path())
                    .filter(|p| {
                        p.file_name()
                            .and_then(|n| n.to_str())
                            .is_some_and(|n| n.starts_with(&format!("{stem}.")))
                    })
                    .collect();
                names.sort();
                for p in names {
                    std::fs::create_dir_all(rdir).map_err(|e| io_err(rdir, e))?;
                    let dst = rdir.join(p.file_name().unwrap_or_default());
                    std::fs::copy(&p, &dst).map_err(|e| {
                        io_err_doing(&dst, format!("cannot copy {}", p.display()), e)
                    })?;
                    copied = true;
                }
            }
            if !copied {
                missing.push(*i);
            }
        }
        Ok(missing)
    }

    /// The shards' traces, each run's from the shard that owns it (`None` when no shard kept
    /// a trace store).
    fn traces(&self) -> Result<Option<TraceSet>, CampaignError> {
        let mut traces: Option<TraceSet> = None;
        for (k, d) in self.dirs.iter().enumerate() {
            let Some(mut set) = TraceSet::read(d)? else {
                continue;
            };
            let mine: std::collections::BTreeSet<u64> = self
                .owner
                .iter()
                .filter(|(_, o)| **o == k)
                .map(|(i, _)| *i)
                .collect();
            set.retain(&mine);
            match &mut traces {
                None => traces = Some(set),
                Some(all) if all.header == set.header => all.runs.append(&mut set.runs),
                Some(_) => {
                    return Err(CampaignError::Merge {
                        reason: format!(
                            "{}: its trace store has another layout than the first shard's",
                            d.display()
                        ),
                    })
                }
            }
        }
        Ok(traces)
    }
}
