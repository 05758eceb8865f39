//! Faults, signals and concurrency on campaign directories, through the binary as an operator
//! meets them (README "Failure behaviour"): two writers on one directory, SIGINT/SIGTERM at
//! random moments and a forced second signal, a full filesystem, non-finite draws and metrics,
//! outputs aimed at inputs, corrupted journals seen by every command, the run count of a
//! resume, closed pipes, absurd thread counts, a 1e8-run plan and a first-step divergence.
//! Every interrupted or failed campaign is resumed and must equal the uninterrupted one byte
//! for byte (`summary.json`, `runs.csv`).

use crate::common::campaign as campaign_common;
use crate::common::faults;

use campaign_common::{fresh_dir, short_spec_toml, write_spec};
use faults::{assert_no_panic, bin, flightbench, snapshot, SmallFs};
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn journal_lines(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("runs.jsonl"))
        .map(|t| t.lines().count())
        .unwrap_or(0)
}

fn manifest(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap()
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: sends a signal to our own child process by its PID.
    let rc = unsafe { libc::kill(child.id() as i32, sig) };
    assert_eq!(rc, 0, "kill({}, {sig})", child.id());
}

/// Start `campaign run` in the background.
fn spawn_campaign(args: &[&str]) -> Child {
    bin()
        .args(["campaign", "run"])
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn flightbench")
}

/// Wait until `dir`'s journal holds at least `n` lines (or the child ended).
fn wait_for_runs(child: &mut Child, dir: &Path, n: usize) {
    let t0 = Instant::now();
    while journal_lines(dir) < n {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the campaign ended before {n} runs"
        );
        assert!(t0.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// `campaign run SPEC --out DIR --resume -q [extra…]`, which must succeed.
fn resume(spec: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec![
        "campaign",
        "run",
        s(spec),
        "--out",
        s(out),
        "--resume",
        "-q",
    ];
    args.extend_from_slice(extra);
    let (code, _, err) = flightbench(&args);
    assert_eq!(code, Some(0), "{}: {err}", args.join(" "));
}

/// An uninterrupted reference campaign of `spec` into `dir`.
fn reference(spec: &Path, dir: &Path) {
    let (code, _, err) = flightbench(&["campaign", "run", s(spec), "--out", s(dir), "-q"]);
    assert_eq!(code, Some(0), "{err}");
}

fn assert_same_tables(a: &Path, b: &Path, what: &str) {
    for f in ["summary.json", "runs.csv"] {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(
            x == y,
            "{what}: {f} differs from the uninterrupted campaign's"
        );
    }
}

/// A stderr that names the exit of a refused command.
fn refused(args: &[&str], code: i32, needle: &str) -> String {
    let (c, _, err) = flightbench(args);
    assert_no_panic(&args.join(" "), &err);
    assert_eq!(c, Some(code), "{}: {err}", args.join(" "));
    assert!(
        err.contains(needle),
        "{}: expected `{needle}` in:\n{err}",
        args.join(" ")
    );
    err
}

#[test]
fn two_writers_never_both_proceed_and_a_killed_holders_lock_is_taken_over() {
    let dir = fresh_dir("faults-lock");
    let spec = write_spec(&dir, "spec.toml", &short_spec_toml(60, ""));
    let out = dir.join("out");
    let mut a = spawn_campaign(&[s(&spec), "--out", s(&out), "--threads", "1", "-q"]);
    wait_for_runs(&mut a, &out, 2);
    let holder = format!("pid {}", a.id());
    // A second writer (a resume), a merge aimed at it and a reader are all refused at once,
    // naming the holder.
    for args in [
        vec![
            "campaign",
            "run",
            s(&spec),
            "--out",
            s(&out),
            "--resume",
            "-q",
        ],
        vec!["campaign", "run", s(&spec), "--out", s(&out), "-q"],
        vec!["campaign", "merge", s(&out), "--out", s(&out)],
        vec!["campaign", "compare", s(&out), "--baseline", s(&out)],
        vec!["campaign", "rerun", s(&out), "--index", "0"],
    ] {
        let err = refused(&args, 2, "in use by another process");
        assert!(err.contains(&holder), "{err}");
    }
    // A merge into a fresh directory locks its target: two merges cannot both write it.
    assert!(
        a.try_wait().unwrap().is_none(),
        "the first writer still runs"
    );
    // SIGKILL leaves the lock file behind; the kernel's lock died with its holder.
    signal(&a, libc::SIGKILL);
    a.wait().unwrap();
    assert!(
        out.join(".lock").exists(),
        "a killed holder leaves its lock file"
    );
    let (code, _, err) = flightbench(&[
        "campaign",
        "run",
        s(&spec),
        "--out",
        s(&out),
        "--resume",
        "-q",
    ]);
    assert_eq!(code, Some(0), "the stale lock is taken over: {err}");
    assert!(!out.join(".lock").exists(), "released on a normal exit");
    let r = dir.join("reference");
    reference(&spec, &r);
    assert_same_tables(&out, &r, "killed, then resumed");
}

#[test]
fn sigint_and_sigterm_at_random_moments_then_resume_equal_the_uninterrupted_campaign() {
    let dir = fresh_dir("faults-signals");
    let spec = write_spec(&dir, "spec.toml", &short_spec_toml(240, ""));
    let r = dir.join("reference");
    reference(&spec, &r);
    // Moments drawn once from a fixed seed, so a failure is reproducible.
    let mut rng = 0x5eed_u64;
    let mut next = || {
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (rng >> 33) as f64 / (1u64 << 31) as f64
    };
    let mut cut_short = 0;
    for (k, sig) in [
        libc::SIGINT,
        libc::SIGTERM,
        libc::SIGINT,
        libc::SIGTERM,
        libc::SIGTERM,
    ]
    .into_iter()
    .enumerate()
    {
        // The moment: after a random number of journalled runs (0: as soon as the manifest
        // exists, before any run finished), wherever the machine's speed puts it in time.
        let after_runs = if k == 0 { 0 } else { (next() * 200.0) as usize };
        let out = dir.join(format!("out-{k}"));
        let mut c = spawn_campaign(&[s(&spec), "--out", s(&out), "--threads", "2", "-q"]);
        let t0 = Instant::now();
        while !out.join("manifest.json").exists() {
            assert!(t0.elapsed() < Duration::from_secs(60));
            std::thread::sleep(Duration::from_millis(1));
        }
        wait_for_runs(&mut c, &out, after_runs);
        let delay = t0.elapsed();
        let sent = Instant::now();
        let _ = unsafe { libc::kill(c.id() as i32, sig) };
        let status = c.wait().unwrap();
        let stopped_in = sent.elapsed();
        println!("signal {sig} after {after_runs} runs ({delay:?}): {status:?} in {stopped_in:?}, {} runs journalled", journal_lines(&out));
        // Prompt: the runs in flight (tens of milliseconds each) finish; generous for a noisy
        // machine, far below the campaign's own length.
        assert!(
            stopped_in < Duration::from_secs(5),
            "stopped in {stopped_in:?}"
        );
        use std::os::unix::process::ExitStatusExt;
        match (status.code(), status.signal()) {
            (Some(code), _) if code == 128 + sig => {
                let m = manifest(&out);
                assert_eq!(m["state"], "interrupted");
                let name = if sig == libc::SIGINT {
                    "SIGINT"
                } else {
                    "SIGTERM"
                };
                assert_eq!(m["stopped_by"], name);
                if journal_lines(&out) < 240 {
                    cut_short += 1;
                }
            }
            // The campaign finished before the signal arrived.
            (Some(0), _) => assert_eq!(manifest(&out)["state"], "complete"),
            other => panic!("signal {sig}: unexpected exit {other:?}"),
        }
        resume(&spec, &out, &[]);
        assert_same_tables(&out, &r, &format!("signal {sig} after {delay:?}"));
    }
    assert!(
        cut_short >= 4,
        "only {cut_short} of 5 signals stopped the campaign mid-way"
    );
}

#[test]
fn a_second_signal_forces_the_exit_and_the_directory_stays_resumable() {
    let dir = fresh_dir("faults-second-signal");
    // Long runs (30 s of flight at 0.1 ms steps, a second or more each), so that the first
    // signal would wait for them.
    // Nothing retained: four such runs would be several GB of MCAP.
    let spec_text = short_spec_toml(4, "")
        .replacen(
            "\"duration_s=8.0\"",
            "\"duration_s=30.0\", \"step_s=0.0001\"",
            1,
        )
        .replacen(
            "policy = \"worst-k\"\nk = 3\nmetric = \"rmse_deg\"",
            "policy = \"none\"",
            1,
        );
    assert!(spec_text.contains("policy = \"none\""));
    let spec = write_spec(&dir, "spec.toml", &spec_text);
    let out = dir.join("out");
    let mut c = spawn_campaign(&[s(&spec), "--out", s(&out), "--threads", "2", "-q"]);
    // Once the manifest exists, the handlers are installed and runs are in flight.
    let t0 = Instant::now();
    while !out.join("manifest.json").exists() {
        assert!(t0.elapsed() < Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(100));
    signal(&c, libc::SIGINT);
    std::thread::sleep(Duration::from_millis(30));
    let sent = Instant::now();
    signal(&c, libc::SIGINT);
    let status = c.wait().unwrap();
    println!("second SIGINT: {status:?} after {:?}", sent.elapsed());
    assert_eq!(status.code(), Some(130));
    // Forced: the runs in flight were abandoned, the manifest was not rewritten.
    assert_eq!(
        manifest(&out)["state"],
        "running",
        "a forced exit does not wait"
    );
    assert_eq!(
        journal_lines(&out),
        0,
        "no run of 300 000 steps finished in 130 ms"
    );
    resume(&spec, &out, &[]);
    assert_eq!(journal_lines(&out), 4);
}

#[test]
fn a_full_disk_is_an_error_naming_the_path_and_the_directory_stays_resumable() {
    let dir = fresh_dir("faults-full");
    let spec = write_spec(&dir, "spec.toml", &short_spec_toml(24, ""));
    let r = dir.join("reference");
    reference(&spec, &r);
    // Sizes that run out in the journal, in the tables and in the retained MCAP files.
    for (k, size) in [16u64 << 10, 160 << 10, 1 << 20].into_iter().enumerate() {
        let fs = SmallFs::mount(&format!("campaign-{k}"), size);
        let out = fs.dir.join("out");
        let (code, _, err) = flightbench(&["campaign", "run", s(&spec), "--out", s(&out), "-q"]);
        println!("{size} bytes: exit {code:?}: {}", err.trim());
        assert_no_panic("full disk", &err);
        assert_eq!(code, Some(1), "{err}");
        assert!(err.contains("No space left on device"), "{err}");
        assert!(err.contains(s(&out)), "the error names the path: {err}");
        let tmp: Vec<String> = fs
            .files(&out)
            .into_iter()
            .filter(|f| f.contains(".tmp"))
            .collect();
        assert!(tmp.is_empty(), "temporaries left behind: {tmp:?}");
        // Space again (the operator cleaned up): the directory resumes to the same result.
        let remount = std::process::Command::new("mount")
            .args(["-o", "remount,size=64m"])
            .arg(&fs.dir)
            .status()
            .unwrap();
        assert!(remount.success());
        resume(&spec, &out, &[]);
        assert_same_tables(&out, &r, &format!("full at {size} bytes, resumed"));
    }
}

#[test]
fn distributions_that_can_draw_non_finite_values_are_refused_at_load() {
    let dir = fresh_dir("faults-nonfinite-dist");
    let normal = "dist = { kind = \"normal\", mean = -0.01, sigma = 0.005 }";
    for (k, (bad, field, value)) in [
        (
            "dist = { kind = \"uniform\", min = -1e308, max = 1e308 }",
            "dispersions[0].dist.max",
            "inf",
        ),
        (
            "dist = { kind = \"normal\", mean = 0.0, sigma = 1e307 }",
            "dispersions[0].dist.sigma",
            "inf",
        ),
        (
            "dist = { kind = \"normal\", mean = 0.0, sigma = inf }",
            "dispersions[0].dist.sigma",
            "inf",
        ),
        (
            "dist = { kind = \"normal\", mean = nan, sigma = 0.1 }",
            "dispersions[0].dist.mean",
            "NaN",
        ),
        (
            "dist = { kind = \"log_normal\", median = 1e300, sigma_ln = 30.0 }",
            "dispersions[0].dist.sigma_ln",
            "inf",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let text = short_spec_toml(4, "").replacen(normal, bad, 1);
        assert!(text.contains(bad));
        let spec = write_spec(&dir, &format!("bad-{k}.toml"), &text);
        let out = dir.join(format!("out-{k}"));
        let err = refused(
            &["campaign", "run", s(&spec), "--out", s(&out), "-q"],
            2,
            field,
        );
        assert!(err.contains(value), "{err}");
        assert!(err.contains(s(&spec)), "names the file: {err}");
        assert!(!out.join("runs.jsonl").exists(), "nothing was run");
    }
}

#[test]
fn a_non_finite_metric_is_an_invalid_run_and_the_directory_stays_usable() {
    use flightbench::campaign::output::{write_journal, Manifest};
    use flightbench::campaign::record::invalidate_non_finite;
    use flightbench::campaign::runner::write_tables;
    use flightbench::campaign::RunStatus;
    let dir = fresh_dir("faults-nonfinite-metric");
    let spec = write_spec(&dir, "spec.toml", &short_spec_toml(8, ""));
    let out = dir.join("out");
    reference(&spec, &out);
    // Run 3's energy came out infinite: the record becomes an invalid run naming the metric.
    let m = Manifest::read(&out).unwrap();
    let mut records = flightbench::campaign::directory::read_journal(&out, false).unwrap();
    records[3].metrics.as_mut().unwrap().ec_j = f64::INFINITY;
    invalidate_non_finite(&mut records[3]);
    match &records[3].status {
        RunStatus::Invalid { reason } => {
            assert!(
                reason.contains("metric ec_j came out non-finite (inf)"),
                "{reason}"
            )
        }
        other => panic!("{other:?}"),
    }
    assert!(records[3].metrics.is_none() && !records[3].passed);
    write_journal(&out, &records).unwrap();
    write_tables(&m.spec, &m.spec_hash, &m.spec_source, &out, &records).unwrap();
    // Readable (rerun validates the directory), resumable (nothing to fly) and comparable.
    let (code, _, err) = flightbench(&["campaign", "rerun", s(&out), "--index", "0"]);
    assert_eq!(code, Some(0), "{err}");
    resume(&spec, &out, &[]);
    let (code, md, err) = flightbench(&["campaign", "compare", s(&out), "--baseline", s(&out)]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        md.contains("no regression") || md.contains("No regression"),
        "{md}"
    );
    let csv = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    assert!(csv.lines().nth(4).unwrap().contains("invalid"), "{csv}");
}

#[test]
fn outputs_never_destroy_inputs_or_campaign_files() {
    let dir = fresh_dir("faults-clobber");
    let spec = write_spec(&dir, "spec.toml", &short_spec_toml(4, ""));
    let out = dir.join("out");
    reference(&spec, &out);
    let before = snapshot(&out);
    for f in [
        "runs.jsonl",
        "summary.json",
        "manifest.json",
        "runs.csv",
        "report.html",
    ] {
        let target = out.join(f);
        for flag in ["--markdown-out", "--json-out"] {
            refused(
                &[
                    "campaign",
                    "compare",
                    s(&out),
                    "--baseline",
                    s(&out),
                    flag,
                    s(&target),
                    "--force",
                ],
                2,
                "refusing to write over a file of the campaign directory",
            );
        }
        refused(
            &[
                "campaign",
                "rerun",
                s(&out),
                "--index",
                "0",
                "--mcap",
                s(&target),
                "--force",
            ],
            2,
            "refusing to write over",
        );
    }
    assert!(snapshot(&out) == before, "nothing of the campaign changed");
    // An unrelated existing file needs --force.
    let note = dir.join("verdict.md");
    std::fs::write(&note, "yesterday").unwrap();
    refused(
        &[
            "campaign",
            "compare",
            s(&out),
            "--baseline",
            s(&out),
            "--markdown-out",
            s(&note),
        ],
        2,
        "pass --force",
    );
    assert_eq!(std::fs::read_to_string(&note).unwrap(), "yesterday");
    let (code, _, err) = flightbench(&[
        "campaign",
        "compare",
        s(&out),
        "--baseline",
        s(&out),
        "--markdown-out",
        s(&note),
        "--force",
    ]);
    assert_eq!(code, Some(0), "{err}");
    assert!(std::fs::read_to_string(&note)
        .unwrap()
        .contains("regression"));
    // A merge aimed at one of its inputs, a campaign aimed at a file.
    refused(
        &["campaign", "merge", s(&out), "--out", s(&out)],
        2,
        "--out is one of the merged directories",
    );
    refused(
        &["campaign", "run", s(&spec), "--out", s(&note), "-q"],
        2,
        "--out must be a directory",
    );
    // A fresh campaign never goes in among someone's files.
    let home = dir.join("home");
    std::fs::create_dir_all(&home).unwrap();
    std::fs::write(home.join("thesis.tex"), "draft").unwrap();
    refused(
        &["campaign", "run", s(&spec), "--out", s(&home), "-q"],
        2,
        "holds other files (thesis.tex)",
    );
    assert_eq!(snapshot(&home).len(), 1, "nothing was added");
    assert!(snapshot(&out) == before, "nothing of the campaign changed");
}

/// A copy of a finished campaign directory with its journal rewritten by `mutate`.
fn corrupted(src: &Path, dst: &Path, mutate: impl Fn(&mut Vec<String>)) {
    let _ = std::fs::remove_dir_all(dst);
    std::fs::create_dir_all(dst).unwrap();
    for f in ["manifest.json", "summary.json", "runs.csv", "report.html"] {
        std::fs::copy(src.join(f), dst.join(f)).unwrap();
    }
    let text = std::fs::read_to_string(src.join("runs.jsonl")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    // In index order, so that line i + 1 holds run i (the journal's own order is the order
    // the runs finished in).
    lines.sort_by_key(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["index"].as_u64());
    mutate(&mut lines);
    let mut joined = lines.join("\n");
    if !joined.ends_with("<torn>") {
        joined.push('\n');
    } else {
        joined.truncate(joined.len() - "<torn>".len());
    }
    std::fs::write(dst.join("runs.jsonl"), joined).unwrap();
}

fn edit(line: &str, f: impl Fn(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value = serde_json::from_str(line).unwrap();
    f(&mut v);
    serde_json::to_string(&v).unwrap()
}

#[test]
fn every_command_sees_a_corrupted_journal_the_same_way_and_changes_nothing() {
    let dir = fresh_dir("faults-corrupt");
    let spec = write_spec(&dir, "spec.toml", &short_spec_toml(6, ""));
    let good = dir.join("good");
    reference(&spec, &good);
    type Mutation = Box<dyn Fn(&mut Vec<String>)>;
    let cases: Vec<(&str, Mutation, &str)> = vec![
        (
            "another seed",
            Box::new(|l| l[2] = edit(&l[2], |v| v["seed"] = 99.into())),
            "line 3: run 2 has seed 99",
        ),
        (
            "index out of range",
            Box::new(|l| l[1] = edit(&l[1], |v| v["index"] = 6.into())),
            "line 2: run 6 lies outside the campaign's 6 runs",
        ),
        (
            "duplicate with another result",
            Box::new(|l| {
                let d = edit(&l[4], |v| v["steps"] = 1.into());
                let d = edit(&d, |v| v["metrics"]["rmse_deg"] = 123.0.into());
                l.push(d);
            }),
            "run 4 recorded twice (lines 5 and 7) with different results",
        ),
        (
            "torn middle line",
            Box::new(|l| l[2].truncate(40)),
            "line 3",
        ),
        (
            "a null metric (a NaN written by an old build)",
            Box::new(|l| l[0] = edit(&l[0], |v| v["metrics"]["ec_j"] = serde_json::Value::Null)),
            "line 1",
        ),
        (
            "a non-finite dispersed value",
            Box::new(|l| {
                l[5] = l[5].replacen(
                    "\"values\":[[\"uncertainty.d_cx\",",
                    "\"values\":[[\"uncertainty.d_cx\",1e999,0],[\"x\",",
                    1,
                )
            }),
            "line 6",
        ),
        (
            "another campaign's targets",
            Box::new(|l| l[1] = l[1].replacen("uncertainty.d_cx", "uncertainty.d_cy", 1)),
            "line 2: run 1 disperses",
        ),
    ];
    for (k, (what, mutate, needle)) in cases.into_iter().enumerate() {
        let bad = dir.join(format!("bad-{k}"));
        corrupted(&good, &bad, mutate);
        let before = snapshot(&bad);
        let merged = dir.join(format!("merged-{k}"));
        let _ = std::fs::remove_dir_all(&merged);
        let mut messages = Vec::new();
        for args in [
            vec!["campaign", "compare", s(&bad), "--baseline", s(&good)],
            vec!["campaign", "compare", s(&good), "--baseline", s(&bad)],
            vec!["campaign", "merge", s(&bad), "--out", s(&merged)],
            vec!["campaign", "rerun", s(&bad), "--index", "0"],
            vec![
                "campaign",
                "run",
                s(&spec),
                "--out",
                s(&bad),
                "--resume",
                "-q",
            ],
        ] {
            let err = refused(&args, 2, needle);
            messages.push(
                err.lines()
                    .find(|l| l.contains(needle))
                    .unwrap_or_default()
                    .to_string(),
            );
            assert!(
                snapshot(&bad) == before,
                "{what}: `{}` changed the directory",
                args.join(" ")
            );
        }
        println!("{what}: {}", messages[0]);
        assert!(
            !merged.join("manifest.json").exists(),
            "{what}: a refused merge wrote nothing"
        );
    }
    // A torn *last* line (a killed writer) is refused by the readers and repaired by a resume.
    let torn = dir.join("torn");
    corrupted(&good, &torn, |l| {
        let last = l.pop().unwrap();
        l.push(format!("{}<torn>", &last[..last.len() / 2]));
    });
    let needle = "the last line is torn";
    refused(
        &["campaign", "compare", s(&torn), "--baseline", s(&good)],
        2,
        needle,
    );
    refused(&["campaign", "rerun", s(&torn), "--index", "0"], 2, needle);
    resume(&spec, &torn, &[]);
    assert_same_tables(&torn, &good, "torn tail repaired by a resume");
}

#[test]
fn a_resume_without_runs_keeps_the_directory_run_count() {
    let dir = fresh_dir("faults-resume-count");
    let spec = write_spec(&dir, "spec.toml", &short_spec_toml(5, ""));
    let out = dir.join("out");
    reference(&spec, &out);
    // The spec file now asks for more; the directory's campaign is what a resume continues.
    write_spec(&dir, "spec.toml", &short_spec_toml(8, ""));
    let (code, _, err) = flightbench(&["campaign", "run", s(&spec), "--out", s(&out), "--resume"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("resuming the directory's 5 runs (the spec says 8"),
        "{err}"
    );
    assert_eq!(journal_lines(&out), 5);
    assert_eq!(manifest(&out)["spec"]["runs"], 5);
    resume(&spec, &out, &["--runs", "8"]);
    assert_eq!(journal_lines(&out), 8);
}

#[test]
fn a_closed_stdout_ends_every_command_quietly() {
    let dir = fresh_dir("faults-pipe");
    let spec = write_spec(&dir, "spec.toml", &short_spec_toml(3, ""));
    let out = dir.join("out");
    reference(&spec, &out);
    for args in [
        vec!["list"],
        vec!["show", "states"],
        vec!["show", "scenario", "herbst-case1"],
        vec!["show", "airframe", "f16-tp1538"],
        vec!["campaign", "show-default"],
        vec!["trim", "--sweep-alpha-deg", "0:40:1"],
        vec!["run", "aoa-ncea", "--json"],
        vec![
            "campaign",
            "compare",
            s(&out),
            "--baseline",
            s(&out),
            "--json",
        ],
        vec!["campaign", "rerun", s(&out), "--index", "1"],
    ] {
        let mut c = bin()
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Close the reading end at once, as `| head -0` would.
        drop(c.stdout.take());
        let o = c.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_no_panic(&args.join(" "), &err);
        assert!(
            !err.contains("Broken pipe") && !err.contains("error"),
            "{}: {err}",
            args.join(" ")
        );
        // Exit 0, as a filter ends (a script with `set -o pipefail` goes on).
        assert_eq!(o.status.code(), Some(0), "{}: {err}", args.join(" "));
    }
}

#[test]
fn absurd_thread_counts_are_capped_and_a_huge_run_count_plans_lazily() {
    let dir = fresh_dir("faults-edges");
    let spec = write_spec(&dir, "spec.toml", &short_spec_toml(3, ""));
    let out = dir.join("threads");
    let (code, _, err) = flightbench(&[
        "campaign",
        "run",
        s(&spec),
        "--out",
        s(&out),
        "--threads",
        "100000",
        "-q",
    ]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("--threads 100000 is far beyond the"), "{err}");
    // 1e8 runs: planned lazily (a list of indices would take 800 MB); stopped after a moment.
    let big = dir.join("big");
    let mut c = spawn_campaign(&[s(&spec), "--out", s(&big), "--runs", "1e8", "-q"]);
    wait_for_runs(&mut c, &big, 4);
    let status = std::fs::read_to_string(format!("/proc/{}/status", c.id())).unwrap();
    let hwm_kb: f64 = status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap();
    signal(&c, libc::SIGTERM);
    let st = c.wait().unwrap();
    println!(
        "1e8 runs planned: peak RSS {:.1} MB, then {st:?}",
        hwm_kb / 1024.0
    );
    assert!(hwm_kb < 200.0 * 1024.0, "peak RSS {hwm_kb} kB");
    assert_eq!(st.code(), Some(143));
    let m = manifest(&big);
    assert_eq!(m["spec"]["runs"], 100_000_000u64);
    assert_eq!(m["state"], "interrupted");
}

#[test]
fn a_run_that_diverges_at_its_first_step_is_reported_as_diverged() {
    let (code, out, err) = flightbench(&[
        "run",
        "herbst-case1",
        "--set",
        "envelope.alpha_max_deg=5",
        "--json",
    ]);
    assert_eq!(code, Some(1), "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["steps"], 0);
    assert_eq!(
        v["status"],
        "diverged at t = 0.000 s: alpha 7.50 deg out of range"
    );
    assert_eq!(v["metrics"]["samples"], 1);
    // In a campaign, the same run is a diverged run (not invalid, not passed).
    let dir = fresh_dir("faults-first-step");
    let text = short_spec_toml(3, "").replacen(
        "\"duration_s=8.0\"",
        "\"duration_s=8.0\", \"envelope.alpha_max_deg=5\"",
        1,
    );
    let spec = write_spec(&dir, "spec.toml", &text);
    let out = dir.join("out");
    reference(&spec, &out);
    let csv = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    for row in csv.lines().skip(1) {
        assert!(
            row.contains(",diverged,false,diverged at t = 0.000 s"),
            "{row}"
        );
    }
}

#[test]
fn a_merge_onto_a_full_disk_leaves_nothing_half_merged_and_can_be_run_again() {
    let dir = fresh_dir("faults-full-merge");
    let spec = write_spec(&dir, "spec.toml", &short_spec_toml(12, ""));
    let r = dir.join("reference");
    reference(&spec, &r);
    let shards: Vec<PathBuf> = (0..2).map(|i| dir.join(format!("shard-{i}"))).collect();
    for (i, d) in shards.iter().enumerate() {
        let shard = format!("{i}/2");
        let (code, _, err) = flightbench(&[
            "campaign",
            "run",
            s(&spec),
            "--out",
            s(d),
            "--shard",
            &shard,
            "-q",
        ]);
        assert_eq!(code, Some(0), "{err}");
    }
    let fs = SmallFs::mount("merge", 96 << 10);
    let out = fs.dir.join("merged");
    let args = [
        "campaign",
        "merge",
        s(&shards[0]),
        s(&shards[1]),
        "--out",
        s(&out),
    ];
    let (code, _, err) = flightbench(&args);
    println!("merge onto 96 KiB: exit {code:?}: {}", err.trim());
    assert_no_panic("merge", &err);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("No space left on device") && err.contains(s(&out)),
        "{err}"
    );
    assert_eq!(
        fs.files(&out),
        Vec::<String>::new(),
        "nothing half-merged is left"
    );
    let remount = std::process::Command::new("mount")
        .args(["-o", "remount,size=64m"])
        .arg(&fs.dir)
        .status()
        .unwrap();
    assert!(remount.success());
    let (code, _, err) = flightbench(&args);
    assert_eq!(code, Some(0), "the same merge again: {err}");
    assert_same_tables(&out, &r, "merged after a full disk");
}

/// The `/log` texts of a file, in order.
fn log_texts(path: &Path) -> Vec<String> {
    use flightbench::telemetry::{read::read_file, topics};
    let file = read_file(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let log = file.channel_id(topics::LOG).expect("/log");
    let desc = file.descriptor(log).unwrap();
    file.messages_on(log)
        .map(|m| {
            file.decode(&desc, m)
                .unwrap()
                .get_field_by_name("message")
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap()
        })
        .collect()
}

#[test]
fn run_mcap_stopped_by_sigterm_or_sigint_leaves_a_complete_file_ending_with_a_log_record() {
    let dir = fresh_dir("faults-run-mcap-signal");
    std::fs::create_dir_all(&dir).unwrap();
    for (sig, name) in [(libc::SIGTERM, "SIGTERM"), (libc::SIGINT, "SIGINT")] {
        let path = dir.join(format!("{name}.mcap"));
        // Ten minutes of flight: it is still running when the signal comes.
        let mut c = bin()
            .args([
                "run",
                "herbst-case1",
                "--set",
                "duration_s=600",
                "--mcap",
                s(&path),
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(800));
        assert!(c.try_wait().unwrap().is_none(), "still flying");
        signal(&c, sig);
        let o = c.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_no_panic(name, &err);
        assert_eq!(o.status.code(), Some(128 + sig), "{name}: {err}");
        assert!(err.contains(&format!("stopped by {name}")), "{err}");
        // A valid, indexed file (inspect validates every CRC and decodes every message)...
        let (code, out, ierr) = flightbench(&["inspect", s(&path)]);
        assert_eq!(code, Some(0), "{name}: inspect: {ierr}");
        assert!(out.contains("CRCs validated"), "{out}");
        // ... whose last log record says how the run ended.
        let logs = log_texts(&path);
        let last = logs.last().expect("a /log record");
        println!("{name}: {} log records, the last: {last}", logs.len());
        assert!(
            last.contains("interrupted"),
            "{name}: last /log record: {last}"
        );
    }
}
