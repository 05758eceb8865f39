//! Retention: the full record of selected runs in `mcap/`.
//!
//! Which runs are kept is [`super::summary::select_retained`] (`all`, `failed`,
//! `worst-k by METRIC`, `none`). How a kept run is written is a [`Retainer`]: it makes one
//! [`RetainedRun`] per run, which observes every frame of the (re-)run as a sink and is then
//! finished with the run's result. Because a run is a pure function of (spec, index), a run
//! selected after the campaign (the worst k are only known at the end) is simply flown again
//! with the retainer attached, and its metrics are checked bit for bit against the recorded
//! ones.
//!
//! [`JsonRetainer`] writes `run-NNNNNN.scenario.toml` (the exact dispersed scenario, runnable
//! with `flightbench run`) and `run-NNNNNN.result.json` (the full run result). A telemetry
//! retainer writing `run-NNNNNN.mcap` plugs in through the same trait.

use super::output::RETAINED_DIR;
use super::record::{run_one, RunRecord};
use super::spec::Campaign;
use super::CampaignError;
use crate::sim::runner::{RunResult, Sink};
use std::path::{Path, PathBuf};

/// One retained run being recorded.
pub trait RetainedRun: Send {
    /// The sink that observes the run's frames.
    fn sink(&mut self) -> &mut dyn Sink;
    /// Finish the files of the run; returns the paths written.
    fn finish(
        self: Box<Self>,
        record: &RunRecord,
        result: &RunResult,
    ) -> Result<Vec<PathBuf>, CampaignError>;
}

/// A way of writing retained runs.
pub trait Retainer: Sync {
    /// Start recording run `index` into `dir` (the `mcap/` directory); `scenario_toml` is the
    /// run's resolved, dispersed scenario.
    fn start(
        &self,
        dir: &Path,
        index: u64,
        scenario_toml: &str,
    ) -> Result<Box<dyn RetainedRun>, CampaignError>;
}

/// The file stem of a retained run.
pub fn run_stem(index: u64) -> String {
    format!("run-{index:06}")
}

/// Writes the dispersed scenario TOML and the full result JSON of a retained run.
#[derive(Debug, Clone, Copy, Default)]
pub struct JsonRetainer;

struct JsonRun {
    dir: PathBuf,
    index: u64,
    scenario_toml: String,
}

impl RetainedRun for JsonRun {
    fn sink(&mut self) -> &mut dyn Sink {
        self
    }

    fn finish(
        self: Box<Self>,
        record: &RunRecord,
        result: &RunResult,
    ) -> Result<Vec<PathBuf>, CampaignError> {
        let stem = run_stem(self.index);
        let toml_path = self.dir.join(format!("{stem}.scenario.toml"));
        super::output::write_atomic(&toml_path, self.scenario_toml.as_bytes())?;
        let json = serde_json::json!({
            "index": record.index,
            "seed": record.seed,
            "values": record.values,
            "status": record.status,
            "passed": record.passed,
            "failed_criteria": record.failed_criteria,
            "result": result,
        });
        let json_path = self.dir.join(format!("{stem}.result.json"));
        let text = serde_json::to_string_pretty(&json).unwrap_or_default();
        super::output::write_atomic(&json_path, format!("{text}\n").as_bytes())?;
        Ok(vec![toml_path, json_path])
    }
}

impl Sink for JsonRun {
    fn observe(&mut self, _frame: &crate::sim::closed_loop::Frame) {}
}

impl Retainer for JsonRetainer {
    fn start(
        &self,
        dir: &Path,
        index: u64,
        scenario_toml: &str,
    ) -> Result<Box<dyn RetainedRun>, CampaignError> {
        Ok(Box::new(JsonRun {
            dir: dir.to_path_buf(),
            index,
            scenario_toml: scenario_toml.to_string(),
        }))
    }
}

/// Fly run `index` with the retainer attached and write its files into `dir`. Returns the
/// record (to compare with a recorded one) and the paths written. A run whose scenario is
/// invalid has no frames: only its scenario (if any) is kept, by the result file.
pub fn record_run(
    campaign: &Campaign,
    index: u64,
    dir: &Path,
    retainer: &dyn Retainer,
) -> Result<(RunRecord, Vec<PathBuf>), CampaignError> {
    std::fs::create_dir_all(dir).map_err(|e| CampaignError::Io {
        path: dir.display().to_string(),
        message: e.to_string(),
    })?;
    let (_, scenario) = super::record::dispersed(campaign, index);
    let toml = match &scenario {
        Ok(s) => s.resolved_toml.clone(),
        Err(reason) => format!("# run {index}: the dispersed scenario is invalid: {reason}\n"),
    };
    let mut retained = retainer.start(dir, index, &toml)?;
    let (record, result) = run_one(campaign, index, &mut [retained.sink()]);
    let paths = match result {
        Some(result) => retained.finish(&record, &result)?,
        None => {
            let stem = run_stem(index);
            let p = dir.join(format!("{stem}.scenario.toml"));
            super::output::write_atomic(&p, toml.as_bytes())?;
            vec![p]
        }
    };
    Ok((record, paths))
}

/// Retain the selected runs of a campaign directory: fly each again with the retainer and
/// check its record equals the recorded one (determinism).
pub fn retain_runs(
    campaign: &Campaign,
    out: &Path,
    recorded: &[RunRecord],
    indices: &[u64],
    retainer: &dyn Retainer,
) -> Result<Vec<PathBuf>, CampaignError> {
    use rayon::prelude::*;
    let dir = out.join(RETAINED_DIR);
    let results: Vec<Result<Vec<PathBuf>, CampaignError>> = indices
        .par_iter()
        .map(|&i| {
            let (rec, paths) = record_run(campaign, i, &dir, retainer)?;
            if let Some(prev) = recorded.iter().find(|r| r.index == i) {
                if prev.metrics != rec.metrics || prev.status != rec.status {
                    return Err(CampaignError::NotReproducible { index: i });
                }
            }
            Ok(paths)
        })
        .collect();
    let mut all = Vec::new();
    for r in results {
        all.extend(r?);
    }
    all.sort();
    Ok(all)
}

/// Remove retained files of runs no longer selected (after an extension the worst k may be
/// other runs). Only `run-NNNNNN.*` files are touched.
pub fn prune(dir: &Path, keep: &[u64]) -> Result<(), CampaignError> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let index = name
            .strip_prefix("run-")
            .and_then(|r| r.split('.').next())
            .and_then(|n| n.parse::<u64>().ok());
        if let Some(i) = index {
            if !keep.contains(&i) {
                std::fs::remove_file(e.path()).map_err(|err| CampaignError::Io {
                    path: e.path().display().to_string(),
                    message: err.to_string(),
                })?;
            }
        }
    }
    Ok(())
}
