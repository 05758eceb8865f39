//! `campaign merge DIR… --out DIR`: shard directories of one campaign into one directory whose
//! `runs.csv` and `summary.json` equal those of an unsharded run.
//!
//! The shards must share the spec hash, the run count and the build, and together hold every
//! index 0..N exactly once; otherwise the error lists the offending directories, overlapping
//! indices or gaps.

use super::directory::CampaignDir;
use super::lock::DirLock;
use super::output::{write_journal, Manifest, Shard, RETAINED_DIR};
use super::retain::{retain_runs, run_stem, Retainer};
use super::runner::write_tables;
use super::spec::Campaign;
use super::summary::{select_retained, Summary};
use super::traces::TraceSet;
use super::CampaignError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Compact list of indices: `3, 7-9, 12` (at most `limit` items, then `…`).
pub fn format_indices(v: &[u64], limit: usize) -> String {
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

/// Merge shard directories into `out`.
pub fn merge(
    dirs: &[PathBuf],
    out: &Path,
    retainer: &dyn Retainer,
) -> Result<Summary, CampaignError> {
    let Some(first_dir) = dirs.first() else {
        return Err(CampaignError::Usage {
            message: "merge needs at least one shard directory".into(),
        });
    };
    // Every shard validated the one way ([`super::directory`]) and share-locked while merged.
    let opened: Vec<CampaignDir> = dirs
        .iter()
        .map(|d| CampaignDir::open(d))
        .collect::<Result<_, _>>()?;
    let manifests: Vec<&Manifest> = opened.iter().map(|d| &d.manifest).collect();
    let first = manifests[0];
    for (d, m) in dirs.iter().zip(&manifests).skip(1) {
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
    let runs = first.spec.runs;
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
    super::output::create_out_dir(out)?;
    let mut lock = DirLock::exclusive(out)?;
    if out.join(super::output::MANIFEST).exists() || out.join(super::output::JOURNAL).exists() {
        return Err(CampaignError::OutputExists {
            dir: out.display().to_string(),
        });
    }
    lock.claim()?;
    let written = write_merged(first, first_dir, dirs, &owner, &records, out, retainer);
    if written.is_err() {
        // A failed merge (a full disk) leaves no half-merged directory: what it wrote goes, so
        // the same merge can simply be run again.
        for f in [
            super::output::JOURNAL,
            super::output::RUNS_CSV,
            super::output::SUMMARY,
            super::output::REPORT,
            super::output::TRACES,
        ] {
            let _ = std::fs::remove_file(out.join(f));
        }
        let _ = std::fs::remove_dir_all(out.join(RETAINED_DIR));
        let _ = super::output::remove_stale_temporaries(out);
    }
    drop(lock);
    written
}

/// Write the merged directory: journal, tables, retained runs, and the manifest last.
fn write_merged(
    first: &Manifest,
    first_dir: &Path,
    dirs: &[PathBuf],
    owner: &BTreeMap<u64, usize>,
    records: &[super::record::RunRecord],
    out: &Path,
    retainer: &dyn Retainer,
) -> Result<Summary, CampaignError> {
    let mut manifest = first.clone();
    manifest.shard = Shard::ALL;
    manifest.state = "complete".into();
    manifest.stopped_by = None;
    manifest.merged_from = dirs.iter().map(|d| d.display().to_string()).collect();
    manifest.timing = None;
    write_journal(out, records)?;
    let summary = write_tables(
        &manifest.spec,
        &manifest.spec_hash,
        &manifest.spec_source,
        out,
        records,
    )?;
    // Retained runs: copy the selected ones from the shards, fly any that no shard kept.
    let selected = select_retained(records, &manifest.spec.retention);
    let rdir = out.join(RETAINED_DIR);
    let mut missing = Vec::new();
    for i in &selected {
        let Some(&k) = owner.get(i) else { continue };
        let src = dirs[k].join(RETAINED_DIR);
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
                std::fs::create_dir_all(&rdir).map_err(|e| CampaignError::Io {
                    path: rdir.display().to_string(),
                    message: e.to_string(),
                })?;
                let dst = rdir.join(p.file_name().unwrap_or_default());
                std::fs::copy(&p, &dst).map_err(|e| CampaignError::Io {
                    path: dst.display().to_string(),
                    message: format!("cannot copy {}: {e}", p.display()),
                })?;
                copied = true;
            }
        }
        if !copied {
            missing.push(*i);
        }
    }
    if !missing.is_empty() {
        let campaign = Campaign::from_manifest(first, first_dir)?;
        retain_runs(&campaign, out, records, &missing, retainer, None)?;
    }
    // The shards' traces, each run's from the shard that owns it.
    let mut traces: Option<TraceSet> = None;
    for (k, d) in dirs.iter().enumerate() {
        let Some(mut set) = TraceSet::read(d)? else {
            continue;
        };
        let mine: std::collections::BTreeSet<u64> = owner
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
    if let Some(t) = &traces {
        t.write(out)?;
    }
    super::report::write_report(out, &manifest.spec, &summary, records, None)?;
    manifest.write(out)?;
    Ok(summary)
}
