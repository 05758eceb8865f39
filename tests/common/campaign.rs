//! Shared helpers for the campaign tests: a short variant of the nightly spec and campaign
//! directories under the target directory.
#![allow(dead_code)]

use flightbench::campaign::run_campaign;
use flightbench::campaign::runner::{NoProgress, Outcome, RunOptions};
use flightbench::campaign::summary::Summary;
use flightbench::campaign::{Campaign, JsonRetainer, DEFAULT_SPEC_TOML};
use std::path::{Path, PathBuf};

/// The nightly spec with `runs` runs over an 8 s Herbst case 1 (the pull-up, the alpha plateau
/// and the roll-rate bump start: every dispersion still acts), retaining the worst 3, plus
/// `extra` TOML appended.
pub fn short_spec_toml(runs: u64, extra: &str) -> String {
    let s = DEFAULT_SPEC_TOML
        .replacen("runs = 500", &format!("runs = {runs}"), 1)
        .replacen("set = []", "set = [\"duration_s=8.0\"]", 1)
        .replacen("k = 10\n", "k = 3\n", 1);
    assert!(s.contains(&format!("runs = {runs}")) && s.contains("duration_s=8.0"));
    assert!(s.contains("k = 3\n"));
    format!("{s}\n{extra}\n")
}

pub fn short_campaign(runs: u64) -> Campaign {
    Campaign::from_toml_str("short.toml", &short_spec_toml(runs, ""), None).unwrap()
}

/// A fresh, empty directory for one test.
pub fn fresh_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.parent().unwrap()).unwrap();
    d
}

pub fn run_into(campaign: &Campaign, dir: &Path, threads: usize) -> Outcome {
    let opts = RunOptions::default().threads(threads);
    run_campaign(campaign, dir, &opts, &mut NoProgress, &JsonRetainer).unwrap()
}

pub fn read(dir: &Path, file: &str) -> String {
    std::fs::read_to_string(dir.join(file)).unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
}

/// Write a spec file into `dir` and return its path.
pub fn write_spec(dir: &Path, name: &str, text: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The indices, ascending, of the `k` worst runs of `summary` that flew: a run whose scenario
/// could not be built (status `invalid`) has no telemetry, so worst-k retention skips it.
pub fn worst_flown(summary: &Summary, k: usize) -> Vec<u64> {
    let mut v: Vec<u64> = summary
        .worst
        .iter()
        .filter(|w| w.status != "invalid")
        .take(k)
        .map(|w| w.index)
        .collect();
    v.sort_unstable();
    v
}
