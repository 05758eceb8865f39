//! Faults of the golden-file classes: nothing a golden holds is ever lost, mixed or passed
//! unchecked.
//!
//! * A golden that is malformed or inconsistent — a non-finite or non-numeric metric, a metric
//!   missing against the metrics module or unknown to it, a header that disagrees with the run,
//!   a trace that is truncated, corrupt, holds a NaN or has the wrong sample count — is bad input:
//!   exit 2 and a message naming the file, the field and the value, never a pass, never a panic.
//!   Each case copies one checked-in golden into a scratch directory, changes one thing, and runs
//!   `flightbench golden check --dir` on it.
//! * A golden directory with a golden missing or a file of no built-in scenario says so.
//! * Blessing and the diff report on a disk that fills up exit 1 with "No space left on device"
//!   and the path, and leave the previous files byte for byte as they were and no temporary.
//! * A report directory aimed at the golden files is refused.
//!
//! The full-disk tests mount a small tmpfs (they need root, as CI runs them; they fail, not
//! skip, where they cannot mount).

use crate::common::faults;

use faults::{assert_no_panic, bin, flightbench, SmallFs};
use flightbench::golden::{self, file::GoldenMetrics, CheckOptions, GoldenError};
use flightbench::sim::scenario::Scenario;
use flightbench::telemetry::read::{read_file, McapFile};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("faults-golden")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Copy the checked-in golden pair of `name` into `to`.
fn copy_golden(name: &str, to: &Path) {
    let (toml, mcap) = golden::file::paths(&golden::default_dir(), name);
    std::fs::create_dir_all(to).unwrap();
    std::fs::copy(&toml, to.join(toml.file_name().unwrap())).unwrap();
    std::fs::copy(&mcap, to.join(mcap.file_name().unwrap())).unwrap();
}

fn golden_text(name: &str) -> String {
    std::fs::read_to_string(golden::file::paths(&golden::default_dir(), name).0).unwrap()
}

/// `text` with the first line that starts with `key = ` replaced by `line` (removed if empty).
fn with_line(text: &str, key: &str, line: &str) -> String {
    let prefix = format!("{key} = ");
    let mut done = false;
    let mut out = String::new();
    for l in text.lines() {
        if !done && l.starts_with(&prefix) {
            done = true;
            if !line.is_empty() {
                out.push_str(line);
                out.push('\n');
            }
            continue;
        }
        out.push_str(l);
        out.push('\n');
    }
    assert!(done, "no line `{key} = …` to change");
    out
}

/// `flightbench golden check NAME… --dir DIR` with the report under DIR/../diff; returns
/// (exit code, stdout, stderr).
fn check_in(dir: &Path, names: &[&str]) -> (Option<i32>, String, String) {
    let diff = dir.with_extension("diff");
    let mut args = vec!["golden", "check"];
    args.extend_from_slice(names);
    args.extend_from_slice(&[
        "--dir",
        dir.to_str().unwrap(),
        "--diff-dir",
        diff.to_str().unwrap(),
    ]);
    flightbench(&args)
}

/// The check is bad input: exit 2, no panic, and stderr names every one of `words`.
#[track_caller]
fn assert_bad_input(
    case: &str,
    (code, stdout, stderr): &(Option<i32>, String, String),
    words: &[&str],
) {
    assert_no_panic(case, stderr);
    assert_eq!(
        *code,
        Some(2),
        "{case}: expected exit 2\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    for w in words {
        assert!(
            stderr.contains(w),
            "{case}: stderr does not name `{w}`:\n{stderr}"
        );
    }
}

/// A scratch directory holding the golden of `name` with its TOML text replaced by `text`.
fn golden_with_toml(case: &str, name: &str, text: &str) -> PathBuf {
    let d = scratch(case).join("golden");
    copy_golden(name, &d);
    std::fs::write(d.join(format!("{name}.toml")), text).unwrap();
    d
}

#[test]
fn the_copied_goldens_pass_unchanged() {
    // The baseline of every mutation below: an unchanged copy passes (exit 0).
    let d = scratch("baseline").join("golden");
    copy_golden("aoa-ncea", &d);
    copy_golden("f16-aoa-ncea", &d);
    let (code, stdout, stderr) = check_in(&d, &["aoa-ncea", "f16-aoa-ncea"]);
    assert_no_panic("baseline", &stderr);
    assert_eq!(code, Some(0), "{stdout}\n{stderr}");
    assert_eq!(stdout.matches(" ok ").count(), 2, "{stdout}");
}

#[test]
fn a_non_finite_or_non_numeric_golden_metric_is_bad_input() {
    let text = golden_text("aoa-ncea");
    for (case, line, value) in [
        ("nan", "rmse_deg = nan", "nan"),
        ("inf", "rmse_deg = inf", "inf"),
        ("minus-inf", "rmse_deg = -inf", "-inf"),
        ("string", "rmse_deg = \"low\"", "\"low\""),
        ("bool", "rmse_deg = true", "true"),
        ("array", "rmse_deg = [0.5]", "[0.5]"),
        ("never-for-a-number", "rmse_deg = \"never\"", "\"never\""),
    ] {
        let d = golden_with_toml(
            &format!("metric-{case}"),
            "aoa-ncea",
            &with_line(&text, "rmse_deg", line),
        );
        let out = check_in(&d, &["aoa-ncea"]);
        assert_bad_input(case, &out, &["aoa-ncea.toml", "metrics.rmse_deg", value]);
    }
    // A count that is not a whole number.
    let d = golden_with_toml(
        "metric-fractional-count",
        "aoa-ncea",
        &with_line(&text, "samples", "samples = 6000.5"),
    );
    assert_bad_input(
        "fractional count",
        &check_in(&d, &["aoa-ncea"]),
        &["aoa-ncea.toml", "metrics.samples", "6000.5", "whole number"],
    );
}

#[test]
fn a_metric_missing_against_the_metrics_module_or_unknown_to_it_is_bad_input() {
    let text = golden_text("herbst-case1");
    // Left out: a scalar and one actuator's statistic.
    for (case, key, field) in [
        ("missing-scalar", "rmse_deg", "metrics.rmse_deg"),
        (
            "missing-actuator",
            "sat_episodes",
            "metrics.actuators.da.sat_episodes",
        ),
    ] {
        let d = golden_with_toml(case, "herbst-case1", &with_line(&text, key, ""));
        assert_bad_input(
            case,
            &check_in(&d, &["herbst-case1"]),
            &["herbst-case1.toml", field, "(absent)"],
        );
    }
    // Unknown names, top level and nested.
    for (case, edited, field, value) in [
        (
            "unknown-scalar",
            text.replacen("[metrics]\n", "[metrics]\nrmse_gamma_deg = 0.25\n", 1),
            "metrics.rmse_gamma_deg",
            "0.25",
        ),
        (
            "unknown-actuator-field",
            text.replacen(
                "[metrics.actuators.da]\n",
                "[metrics.actuators.da]\nmax_cmd_gap_rad = 0.125\n",
                1,
            ),
            "metrics.actuators.da.max_cmd_gap_rad",
            "0.125",
        ),
        (
            "unknown-actuator",
            format!("{text}\n[metrics.actuators.dq]\nsat_episodes = 3\n"),
            "metrics.actuators.dq.sat_episodes",
            "3",
        ),
    ] {
        let d = golden_with_toml(case, "herbst-case1", &edited);
        assert_bad_input(
            case,
            &check_in(&d, &["herbst-case1"]),
            &["herbst-case1.toml", field, value, "not a metric"],
        );
    }
}

#[test]
fn a_metric_added_with_a_declared_default_is_compared_not_skipped() {
    // A golden that predates `time_outside_tables_s` (as the surrogate goldens once did)
    // stands for its default 0, which the check compares (it is in the metrics, and counted):
    // it still passes, and a run outside the tables would fail it.
    let older = with_line(&golden_text("herbst-case1"), "time_outside_tables_s", "");
    let d = golden_with_toml("default-missing", "herbst-case1", &older);
    let raw = GoldenMetrics::load(&golden::file::paths(&d, "herbst-case1").0).unwrap();
    assert!(!raw.metrics.contains_key("time_outside_tables_s"));
    let (g, ..) = golden::workflow::load(&d, "herbst-case1").unwrap();
    assert_eq!(g.metrics.get("time_outside_tables_s"), Some(&Some(0.0)));
    assert_eq!(g.metrics.len(), golden::file::metric_specs().len());
    let (code, stdout, stderr) = check_in(&d, &["herbst-case1"]);
    assert_eq!(code, Some(0), "{stdout}\n{stderr}");
    // An F-16 golden holds it; a wrong value there fails the check as a moved metric (exit 1).
    let text = golden_text("f16-aoa-ncea");
    let d = golden_with_toml(
        "default-moved",
        "f16-aoa-ncea",
        &with_line(
            &text,
            "time_outside_tables_s",
            "time_outside_tables_s = 0.5",
        ),
    );
    let (code, stdout, stderr) = check_in(&d, &["f16-aoa-ncea"]);
    assert_no_panic("default moved", &stderr);
    assert_eq!(code, Some(1), "{stdout}\n{stderr}");
    assert!(stderr.contains("metric time_outside_tables_s"), "{stderr}");
}

#[test]
fn a_header_that_disagrees_with_the_run_is_bad_input() {
    let text = golden_text("aoa-ncea");
    for (case, key, line, words) in [
        (
            "steps",
            "steps",
            "steps = 5999",
            &["golden.steps", "5999", "6000"][..],
        ),
        (
            "decimation",
            "trace_every_steps",
            "trace_every_steps = 10",
            &["golden.trace_rate_hz", "golden.trace_every_steps = 10"][..],
        ),
        (
            "rate",
            "trace_rate_hz",
            "trace_rate_hz = 20.0",
            &["golden.trace_rate_hz", "20"][..],
        ),
        (
            "scenario",
            "scenario",
            "scenario = \"aoa-cea1\"",
            &["golden.scenario", "\"aoa-cea1\"", "aoa-ncea"][..],
        ),
        (
            "trace",
            "trace",
            "trace = \"aoa-cea1.mcap\"",
            &["golden.trace", "\"aoa-cea1.mcap\""][..],
        ),
        (
            "zero-decimation",
            "trace_every_steps",
            "trace_every_steps = 0",
            &["golden.trace_every_steps", "0"][..],
        ),
        (
            "negative-steps",
            "steps",
            "steps = -1",
            &["steps", "-1"][..],
        ),
    ] {
        let d = golden_with_toml(
            &format!("header-{case}"),
            "aoa-ncea",
            &with_line(&text, key, line),
        );
        let mut w = vec!["aoa-ncea.toml"];
        w.extend_from_slice(words);
        assert_bad_input(case, &check_in(&d, &["aoa-ncea"]), &w);
    }
}

/// The golden trace of `name` read back, changed by `edit`, and written as a golden trace again
/// (every message kept) into a scratch directory beside the unchanged TOML.
fn golden_with_trace(
    case: &str,
    name: &str,
    edit: impl FnOnce(&mut McapFile),
    every: u64,
) -> PathBuf {
    let d = scratch(case).join("golden");
    copy_golden(name, &d);
    let mut file = read_file(&golden::file::paths(&golden::default_dir(), name).1).unwrap();
    edit(&mut file);
    let bytes = golden::file::decimated_trace(&file, every).unwrap();
    std::fs::write(d.join(format!("{name}.mcap")), bytes).unwrap();
    d
}

/// Set field `field` of message `k` on `topic` to `value` (re-encoded with its own schema).
fn set_sample(file: &mut McapFile, topic: &str, k: usize, field: &str, value: f64) {
    use prost::Message as _;
    let id = *file
        .channels
        .iter()
        .find(|(_, c)| c.topic == topic)
        .map(|(id, _)| id)
        .unwrap();
    let desc = file.descriptor(id).unwrap();
    let idx = file
        .messages
        .iter()
        .enumerate()
        .filter(|(_, m)| m.channel_id == id)
        .nth(k)
        .map(|(i, _)| i)
        .unwrap();
    let mut msg = file.decode(&desc, &file.messages[idx]).unwrap();
    // In the field's own type: a derived signal is stored as float.
    let v = match desc.get_field_by_name(field).map(|f| f.kind()) {
        Some(prost_reflect::Kind::Float) => prost_reflect::Value::F32(value as f32),
        _ => prost_reflect::Value::F64(value),
    };
    msg.set_field_by_name(field, v);
    file.messages[idx].data = msg.encode_to_vec();
}

#[test]
fn a_golden_trace_that_is_truncated_corrupt_non_finite_or_short_is_bad_input() {
    let (_, mcap) = golden::file::paths(&golden::default_dir(), "aoa-ncea");
    let bytes = std::fs::read(&mcap).unwrap();
    let mut flipped = bytes.clone();
    let k = flipped.len() / 2;
    flipped[k] ^= 0x5a;
    for (case, data) in [
        ("truncated", bytes[..bytes.len() * 2 / 3].to_vec()),
        ("truncated-header", bytes[..5].to_vec()),
        ("flipped", flipped),
        ("empty", Vec::new()),
        ("not-mcap", b"# not a trace\n".to_vec()),
    ] {
        let d = scratch(&format!("trace-{case}")).join("golden");
        copy_golden("aoa-ncea", &d);
        std::fs::write(d.join("aoa-ncea.mcap"), data).unwrap();
        assert_bad_input(case, &check_in(&d, &["aoa-ncea"]), &["aoa-ncea.mcap"]);
    }
    // Non-finite samples: NaN and infinities in a compared signal.
    for (case, value, shown) in [
        ("nan", f64::NAN, "NaN"),
        ("inf", f64::INFINITY, "inf"),
        ("minus-inf", f64::NEG_INFINITY, "-inf"),
    ] {
        let d = golden_with_trace(
            &format!("trace-sample-{case}"),
            "aoa-ncea",
            |f| set_sample(f, "/plant/state", 150, "alpha_deg", value),
            1,
        );
        assert_bad_input(
            case,
            &check_in(&d, &["aoa-ncea"]),
            &[
                "aoa-ncea.mcap",
                "/plant/state.alpha_deg",
                "message 150",
                "t = 15.000 s",
                shown,
            ],
        );
    }
    // Wrong sample counts: every other sample kept, and one message dropped.
    let d = golden_with_trace("trace-decimated", "aoa-ncea", |_| {}, 2);
    assert_bad_input(
        "decimated twice",
        &check_in(&d, &["aoa-ncea"]),
        &["aoa-ncea.mcap", "sample count", "151", "301"],
    );
    let d = golden_with_trace(
        "trace-dropped",
        "aoa-ncea",
        |f| {
            let id = *f
                .channels
                .iter()
                .find(|(_, c)| c.topic == "/reference")
                .unwrap()
                .0;
            let k = f.messages.iter().position(|m| m.channel_id == id).unwrap() + 100;
            assert_eq!(f.messages[k].channel_id, id);
            f.messages.remove(k);
        },
        1,
    );
    assert_bad_input(
        "one message dropped",
        &check_in(&d, &["aoa-ncea"]),
        &[
            "aoa-ncea.mcap",
            "topic `/reference` sample count",
            "300",
            "301",
        ],
    );
}

#[test]
fn a_golden_trace_of_another_run_is_bad_input() {
    // The trace of another scenario beside this header.
    let d = scratch("trace-swapped").join("golden");
    copy_golden("aoa-ncea", &d);
    std::fs::copy(
        golden::file::paths(&golden::default_dir(), "aoa-cea1").1,
        d.join("aoa-ncea.mcap"),
    )
    .unwrap();
    assert_bad_input(
        "swapped",
        &check_in(&d, &["aoa-ncea"]),
        &["aoa-ncea.mcap", "scenario", "aoa-cea1"],
    );
    // Same scenario and hash in the metadata, but the airframe it records is another.
    let f16 = read_file(&golden::file::paths(&golden::default_dir(), "f16-aoa-ncea").1).unwrap();
    let f16_airframe = f16
        .attachments
        .iter()
        .find(|a| a.name == "airframe.toml")
        .unwrap()
        .data
        .clone();
    let d = golden_with_trace(
        "trace-airframe",
        "aoa-ncea",
        |f| {
            let a = f
                .attachments
                .iter_mut()
                .find(|a| a.name == "airframe.toml")
                .unwrap();
            a.data = f16_airframe;
        },
        1,
    );
    assert_bad_input(
        "airframe",
        &check_in(&d, &["aoa-ncea"]),
        &["aoa-ncea.mcap", "airframe.toml", "surrogate"],
    );
}

#[test]
fn a_missing_golden_is_named_and_the_other_scenarios_are_still_checked() {
    let d = scratch("dir-missing").join("golden");
    copy_golden("aoa-ncea", &d);
    let (code, stdout, stderr) = check_in(&d, &["aoa-ncea", "aoa-cea1"]);
    assert_no_panic("missing", &stderr);
    assert_eq!(code, Some(2), "{stdout}\n{stderr}");
    let missing = d.join("aoa-cea1.toml");
    assert!(
        stderr.contains("no golden for scenario `aoa-cea1`")
            && stderr.contains(&missing.display().to_string())
            && stderr.contains("golden bless aoa-cea1"),
        "{stderr}"
    );
    // The present golden was checked and passed; the table says which one is missing.
    assert!(
        stdout
            .lines()
            .any(|l| l.starts_with("aoa-ncea ") && l.contains(" ok ")),
        "{stdout}"
    );
    assert!(
        stdout
            .lines()
            .any(|l| l.starts_with("aoa-cea1 ") && l.contains("BAD INPUT")),
        "{stdout}"
    );
    // Only the trace missing: named as unreadable.
    std::fs::remove_file(d.join("aoa-ncea.mcap")).unwrap();
    let out = check_in(&d, &["aoa-ncea"]);
    assert_bad_input(
        "trace missing",
        &out,
        &[
            &d.join("aoa-ncea.mcap").display().to_string(),
            "cannot read",
        ],
    );
    // A golden directory that does not exist.
    let nowhere = d.join("nowhere");
    assert_bad_input(
        "no directory",
        &check_in(&nowhere, &["aoa-ncea"]),
        &[&nowhere.display().to_string(), "cannot read"],
    );
}

#[test]
fn an_unknown_golden_file_in_the_directory_is_reported() {
    let d = scratch("dir-unknown").join("golden");
    copy_golden("aoa-ncea", &d);
    // A golden of a renamed scenario, a stray trace, and files that are no goldens at all.
    std::fs::copy(d.join("aoa-ncea.toml"), d.join("aoa-ncea-old.toml")).unwrap();
    std::fs::copy(d.join("aoa-ncea.mcap"), d.join("renamed.mcap")).unwrap();
    std::fs::write(d.join("README.md"), "notes\n").unwrap();
    std::fs::create_dir_all(d.join("scratch.toml")).unwrap();
    let (code, stdout, stderr) = check_in(&d, &["aoa-ncea"]);
    assert_no_panic("unknown", &stderr);
    assert_eq!(code, Some(2), "{stdout}\n{stderr}");
    for f in ["aoa-ncea-old.toml", "renamed.mcap"] {
        let p = d.join(f).display().to_string();
        assert!(
            stderr.contains(&format!("{p}: not a golden file of any built-in scenario")),
            "{f}: {stderr}"
        );
    }
    assert!(
        !stderr.contains("README.md") && !stderr.contains("scratch.toml"),
        "{stderr}"
    );
    assert!(
        stdout
            .lines()
            .any(|l| l.starts_with("aoa-ncea ") && l.contains(" ok ")),
        "the known golden is still checked: {stdout}"
    );
    // Through the library: the same two files, nothing else.
    let unknown = golden::audit_dir(&d, &Scenario::builtin_names()).unwrap();
    assert_eq!(
        unknown,
        [d.join("aoa-ncea-old.toml"), d.join("renamed.mcap")]
    );
    assert!(
        golden::audit_dir(&golden::default_dir(), &Scenario::builtin_names())
            .unwrap()
            .is_empty()
    );
}

/// `flightbench golden bless NAME --dir DIR` outside CI.
fn bless_into(dir: &Path, name: &str) -> (Option<i32>, String, String) {
    let out = bin()
        .args(["golden", "bless", name, "--dir", dir.to_str().unwrap()])
        .env_remove("CI")
        .env_remove(golden::BLESS_ENV)
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn contents(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(base: &Path, d: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                let rel = p.strip_prefix(base).unwrap().display().to_string();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

#[test]
fn bless_on_a_full_disk_fails_cleanly_and_keeps_the_previous_golden() {
    let fs = SmallFs::mount("golden-bless", 4 << 20);
    let dir = fs.dir.join("golden");
    let (code, stdout, stderr) = bless_into(&dir, "aoa-cea1");
    assert_eq!(code, Some(0), "{stdout}\n{stderr}");
    let before = contents(&dir);
    assert_eq!(
        before.keys().collect::<Vec<_>>(),
        ["aoa-cea1.mcap", "aoa-cea1.toml"]
    );
    let trace_len = before["aoa-cea1.mcap"].len() as u64;
    let page = 4096;
    // (a) No room for the trace; (b) room for the trace (to the page) but not for the metrics
    // file, so the failure comes after one complete temporary was written.
    for (case, leave, failing) in [
        ("no room", 64 << 10, "aoa-cea1.mcap"),
        (
            "room for the trace only",
            trace_len.div_ceil(page) * page,
            "aoa-cea1.toml",
        ),
    ] {
        let _ = std::fs::remove_file(fs.dir.join("ballast"));
        fs.fill_leaving(leave);
        let (code, stdout, stderr) = bless_into(&dir, "aoa-cea1");
        assert_no_panic(case, &stderr);
        assert_eq!(code, Some(1), "{case}: {stdout}\n{stderr}");
        let path = dir.join(failing).display().to_string();
        assert!(
            stderr.contains(&format!("{path}: No space left on device (os error 28)")),
            "{case}: expected the error to name {path} (free before: {} bytes):\n{stderr}",
            leave
        );
        assert_eq!(
            contents(&dir),
            before,
            "{case}: the previous golden changed"
        );
        assert_eq!(
            fs.files(&fs.dir),
            ["ballast", "golden/aoa-cea1.mcap", "golden/aoa-cea1.toml"],
            "{case}: a temporary was left behind"
        );
    }
    // A first bless on a full disk leaves nothing at all (no half pair).
    let fresh = fs.dir.join("fresh");
    let (code, _, stderr) = bless_into(&fresh, "aoa-cea2");
    assert_no_panic("fresh", &stderr);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("No space left on device (os error 28)"),
        "{stderr}"
    );
    assert!(fs.files(&fresh).is_empty(), "{:?}", fs.files(&fresh));
    // With room again the golden is blessed and passes.
    std::fs::remove_file(fs.dir.join("ballast")).unwrap();
    let (code, _, stderr) = bless_into(&dir, "aoa-cea1");
    assert_eq!(code, Some(0), "{stderr}");
    let (code, stdout, stderr) = check_in(&dir, &["aoa-cea1"]);
    assert_eq!(code, Some(0), "{stdout}\n{stderr}");
}

/// A what-if check of `aoa-cea1` against the golden in `dir`, reports under `diff`.
fn what_if(dir: &Path, diff: &Path, k1: &str) -> (Option<i32>, String, String) {
    let set = format!("controller.k1=[{k1},{k1}]");
    flightbench(&[
        "golden",
        "check",
        "aoa-cea1",
        "--dir",
        dir.to_str().unwrap(),
        "--diff-dir",
        diff.to_str().unwrap(),
        "--set",
        &set,
    ])
}

#[test]
fn the_diff_report_on_a_full_disk_fails_cleanly_and_keeps_the_previous_report() {
    let dir = scratch("report-full").join("golden");
    copy_golden("aoa-cea1", &dir);
    // A report holds the full-rate actual run (about 7 MB) and the plots.
    let fs = SmallFs::mount("golden-report", 32 << 20);
    let diff = fs.dir.join("diff");
    let (code, _, stderr) = what_if(&dir, &diff, "8.4");
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("report, plots"), "{stderr}");
    let report = diff.join("aoa-cea1");
    let before = contents(&report);
    assert!(before.contains_key("report.md") && before.contains_key("actual.mcap"));
    assert!(before
        .keys()
        .any(|k| k.starts_with("plots/") && k.ends_with(".svg")));
    let mcap_len = before["actual.mcap"].len() as u64;
    // (a) No room for the actual run; (b) room for it but not for all the plots, so the
    // failure comes with a half-filled temporary directory.
    for (case, leave) in [
        ("no room", 16 << 10),
        ("room for the run only", mcap_len + (256 << 10)),
    ] {
        let _ = std::fs::remove_file(fs.dir.join("ballast"));
        fs.fill_leaving(leave);
        let (code, stdout, stderr) = what_if(&dir, &diff, "8.6");
        assert_no_panic(case, &stderr);
        assert_eq!(code, Some(1), "{case}: {stdout}\n{stderr}");
        assert!(
            stderr.contains(&format!("{}/", report.display()))
                && stderr.contains("No space left on device (os error 28)"),
            "{case}: {stderr}"
        );
        // The regression itself is still reported.
        assert!(
            stderr.contains("golden `aoa-cea1` FAILED"),
            "{case}: {stderr}"
        );
        assert_eq!(
            contents(&report),
            before,
            "{case}: the previous report changed"
        );
        let mut expected: Vec<String> = before
            .keys()
            .map(|k| format!("diff/aoa-cea1/{k}"))
            .collect();
        expected.push(String::from("ballast"));
        expected.sort();
        assert_eq!(
            fs.files(&fs.dir),
            expected,
            "{case}: a temporary was left behind"
        );
    }
    // The goldens were inputs only.
    assert_eq!(contents(&dir).len(), 2);
    // With room again the new report replaces the old one.
    std::fs::remove_file(fs.dir.join("ballast")).unwrap();
    let (code, _, stderr) = what_if(&dir, &diff, "8.6");
    assert_eq!(code, Some(1), "{stderr}");
    assert_ne!(contents(&report)["report.md"], before["report.md"]);
    assert_eq!(
        fs.files(&fs.dir)
            .iter()
            .filter(|f| !f.starts_with("diff/aoa-cea1/"))
            .count(),
        0
    );
}

#[test]
fn a_report_directory_aimed_at_the_goldens_is_refused() {
    // Goldens in <root>/aoa-cea1/: the report of aoa-cea1 under <root> would replace them.
    let root = scratch("report-clobber");
    let dir = root.join("aoa-cea1");
    copy_golden("aoa-cea1", &dir);
    let goldens = contents(&dir);
    let (code, stdout, stderr) = what_if(&dir, &root, "8.4");
    assert_no_panic("report over goldens", &stderr);
    assert_eq!(code, Some(2), "{stdout}\n{stderr}");
    assert!(
        stderr.contains("refusing to write over an input"),
        "{stderr}"
    );
    assert_eq!(contents(&dir), goldens);
    // An existing directory that is not a report is not replaced.
    let elsewhere = scratch("report-not-a-report");
    let golden_dir = elsewhere.join("golden");
    copy_golden("aoa-cea1", &golden_dir);
    let victim = elsewhere.join("diff").join("aoa-cea1");
    std::fs::create_dir_all(&victim).unwrap();
    std::fs::write(victim.join("notes.txt"), "keep me\n").unwrap();
    let (code, _, stderr) = what_if(&golden_dir, &elsewhere.join("diff"), "8.4");
    assert_no_panic("not a report", &stderr);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("is not a golden diff report") && stderr.contains("notes.txt"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read_to_string(victim.join("notes.txt")).unwrap(),
        "keep me\n"
    );
    // A report file that is a hard link to a golden file.
    std::fs::remove_file(victim.join("notes.txt")).unwrap();
    std::fs::hard_link(golden_dir.join("aoa-cea1.toml"), victim.join("report.md")).unwrap();
    let (code, _, stderr) = what_if(&golden_dir, &elsewhere.join("diff"), "8.4");
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("refusing to write over an input"),
        "{stderr}"
    );
    assert_eq!(contents(&golden_dir), goldens);
}

#[test]
fn library_errors_say_bad_input_or_failure() {
    let sc = Scenario::load("aoa-ncea", &[]).unwrap();
    let rec = golden::record(&sc).unwrap();
    // Bad input: no golden.
    let d = scratch("lib-missing");
    let e = golden::check(&d, &rec, CheckOptions::default()).unwrap_err();
    assert!(
        matches!(e, GoldenError::Missing { .. }) && e.is_bad_input(),
        "{e}"
    );
    // Bad input: a malformed golden.
    copy_golden("aoa-ncea", &d);
    let text = with_line(&golden_text("aoa-ncea"), "rmse_deg", "rmse_deg = nan");
    std::fs::write(d.join("aoa-ncea.toml"), text).unwrap();
    let e = golden::check(&d, &rec, CheckOptions::default()).unwrap_err();
    assert!(e.is_bad_input(), "{e}");
    // Failure, not bad input: the golden directory cannot be written (a file is in the way).
    let blocked = scratch("lib-blocked");
    std::fs::write(blocked.join("golden"), "a file, not a directory\n").unwrap();
    let e = golden::write_golden(&blocked.join("golden"), &rec).unwrap_err();
    assert!(!e.is_bad_input(), "{e}");
    assert!(
        e.to_string()
            .contains(&blocked.join("golden").display().to_string()),
        "{e}"
    );
}
