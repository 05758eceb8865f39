//! The Slurm example `deploy/slurm-campaign.sh` through a real Slurm cluster (CI brings a
//! single-node one up with `deploy/slurm/local-cluster.sh` before the tests):
//!
//! - a 4-task job array gives 4 shards whose merge equals the unsharded campaign byte for byte;
//! - a task stopped mid-way by `scancel --signal=TERM` leaves its shard `interrupted` with a
//!   partial journal and exits 143; a resubmission that forgets to name the shard is refused
//!   and changes nothing; the task submitted again with its shard resumes it, and the merge
//!   again equals the unsharded campaign.
//!
//! Without the Slurm commands or a controller that answers, the test fails (it never skips) and
//! names the command that brings the cluster up.

#[path = "common/mod.rs"]
mod shared;
use shared::campaign as campaign_common;
use shared::faults;

use campaign_common::{fresh_dir, short_spec_toml, write_spec};
use faults::snapshot;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const BRING_UP: &str = "bash deploy/slurm/local-cluster.sh";
const SHARDS: u64 = 4;
/// Runs of the sharded campaign (8 s flights).
const RUNS: u64 = 40;
/// Runs of the interrupted campaign: enough that a one-CPU task is still flying when it is
/// signalled.
const RUNS_LONG: u64 = 4000;
/// Journal lines a task must have written before it is signalled.
const SIGNAL_AFTER: usize = 20;
/// Bound of every wait on the cluster.
const PATIENCE: Duration = Duration::from_secs(150);

/// Progress on stderr itself, not through the test harness's capture: CI's log shows what the
/// test did even when it passes.
macro_rules! say {
    ($($t:tt)*) => {{
        let _ = writeln!(std::io::stderr(), "slurm: {}", format_args!($($t)*));
    }};
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn on_path(cmd: &str) -> bool {
    use std::os::unix::fs::PermissionsExt;
    let Some(path) = std::env::var_os("PATH") else {
        return false;
    };
    std::env::split_paths(&path).any(|d| {
        std::fs::metadata(d.join(cmd))
            .map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
            .unwrap_or(false)
    })
}

fn run(cmd: &str, args: &[&str]) -> Output {
    Command::new(cmd)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("running {cmd}: {e}"))
}

/// Fail (never skip) unless the Slurm commands are there and a node takes jobs.
fn require_cluster() {
    let missing: Vec<&str> = ["sbatch", "squeue", "scancel", "sinfo", "scontrol"]
        .into_iter()
        .filter(|c| !on_path(c))
        .collect();
    assert!(
        missing.is_empty(),
        "this test runs the campaign on Slurm, and {} not on PATH: install and start a \
         single-node cluster (as root) with `{BRING_UP}`",
        missing.join(", ") + if missing.len() == 1 { " is" } else { " are" }
    );
    let out = run("sinfo", &["-h", "-o", "%T"]);
    assert!(
        out.status.success(),
        "no Slurm controller answers (sinfo: {}); start the cluster with `{BRING_UP}`",
        text(&out.stderr).trim()
    );
    let states = text(&out.stdout);
    assert!(
        states
            .lines()
            .any(|l| matches!(l.trim(), "idle" | "mixed" | "allocated" | "completing")),
        "no Slurm node takes jobs (sinfo node states: {:?}); start the cluster with `{BRING_UP}`",
        states.trim()
    );
    say!("cluster up, node states {:?}", states.trim());
}

fn journal_lines(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("runs.jsonl"))
        .map(|t| t.lines().count())
        .unwrap_or(0)
}

fn manifest(dir: &Path) -> serde_json::Value {
    let p = dir.join("manifest.json");
    let t = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&t).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Runs of a campaign of `runs` runs that fall in shard `k` of [`SHARDS`].
fn shard_runs(runs: u64, k: u64) -> usize {
    (0..runs).filter(|i| i % SHARDS == k).count()
}

fn assert_same_tables(a: &Path, b: &Path, what: &str) {
    for f in ["summary.json", "runs.csv"] {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap_or_else(|e| panic!("{}: {e}", a.join(f).display())),
            std::fs::read(b.join(f)).unwrap_or_else(|e| panic!("{}: {e}", b.join(f).display())),
        );
        assert!(
            x == y,
            "{what}: {f} differs from the unsharded campaign's ({} vs {})",
            a.display(),
            b.display()
        );
    }
}

fn flightbench() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flightbench"))
}

/// An unsharded campaign of `spec`, run directly.
fn reference(spec: &Path, out: &Path, extra: &[&str]) {
    let t0 = Instant::now();
    let o = flightbench()
        .args([
            "campaign",
            "run",
            s(spec),
            "--out",
            s(out),
            "--threads",
            "2",
            "-q",
        ])
        .args(extra)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "reference campaign: {}",
        text(&o.stderr)
    );
    say!(
        "reference (unsharded, direct): {} [{:.1} s]",
        text(&o.stdout).lines().next().unwrap_or("").trim(),
        t0.elapsed().as_secs_f64()
    );
}

fn merge(root: &Path, out: &Path) {
    let dirs: Vec<PathBuf> = (0..SHARDS)
        .map(|k| root.join(format!("shard-{k}")))
        .collect();
    let o = flightbench()
        .args(["campaign", "merge"])
        .args(&dirs)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "merge: {}", text(&o.stderr));
    say!("{}", text(&o.stdout).trim());
}

/// The jobs this test submitted and where their logs go. On a failure it cancels the jobs it
/// left behind and prints every Slurm log.
struct Cluster {
    root: PathBuf,
    logs: PathBuf,
    jobs: Vec<String>,
}

impl Cluster {
    fn new(root: &Path) -> Self {
        let logs = root.join("logs");
        std::fs::create_dir_all(&logs).unwrap();
        Cluster {
            root: root.to_path_buf(),
            logs,
            jobs: Vec::new(),
        }
    }

    /// `sbatch deploy/slurm-campaign.sh ARGS` as an array `array` whose shards go to `out_root`,
    /// one CPU per task. With `wait`, returns when the array has ended.
    fn sbatch(
        &mut self,
        out_root: &Path,
        array: &str,
        wait: bool,
        args: &[&str],
    ) -> (String, Output) {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/slurm-campaign.sh");
        let mut c = Command::new("sbatch");
        c.arg("--parsable");
        if wait {
            c.arg("--wait");
        }
        c.arg(format!("--array={array}"))
            .args(["--cpus-per-task=1", "--time=00:05:00"])
            .arg("--job-name=flightbench-test")
            .arg(format!("--output={}/slurm-%A_%a.log", s(&self.logs)))
            .arg(format!("--chdir={}", s(&self.root)))
            .arg(&script)
            .args(args)
            .env("FLIGHTBENCH", env!("CARGO_BIN_EXE_flightbench"))
            .env("OUT_ROOT", out_root);
        let o = c.output().expect("running sbatch");
        let id = text(&o.stdout)
            .lines()
            .next()
            .unwrap_or("")
            .split(';')
            .next()
            .unwrap_or("")
            .trim()
            .to_string();
        assert!(
            !id.is_empty() && id.bytes().all(|b| b.is_ascii_digit()),
            "sbatch printed no job id (exit {:?}): {}{}",
            o.status.code(),
            text(&o.stdout),
            text(&o.stderr)
        );
        self.jobs.push(id.clone());
        (id, o)
    }

    fn log(&self, job: &str, task: u64) -> String {
        let p = self.logs.join(format!("slurm-{job}_{task}.log"));
        std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
    }

    /// Wait until no task of `job` is pending, running or completing.
    fn wait_gone(&self, job: &str) {
        let t0 = Instant::now();
        loop {
            let o = run("squeue", &["-h", "-j", job, "-o", "%i %T"]);
            // squeue refuses a job id the controller has already purged: gone as well.
            if o.status.success() && text(&o.stdout).trim().is_empty() || !o.status.success() {
                return;
            }
            assert!(
                t0.elapsed() < PATIENCE,
                "job {job} still queued after {PATIENCE:?}:\n{}",
                text(&o.stdout)
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    /// (task id, state) of each queued task of the array `job`.
    fn task_states(&self, job: &str) -> Vec<(String, String)> {
        let o = run("squeue", &["-h", "-r", "-j", job, "-o", "%K %T"]);
        text(&o.stdout)
            .lines()
            .filter_map(|l| l.split_once(' '))
            .map(|(a, b)| (a.trim().to_string(), b.trim().to_string()))
            .collect()
    }

    /// `Key=value` of `scontrol show job ID`.
    fn job_field(&self, id: &str, key: &str) -> String {
        let o = run("scontrol", &["show", "job", id]);
        assert!(
            o.status.success(),
            "scontrol show job {id}: {}",
            text(&o.stderr)
        );
        let t = text(&o.stdout);
        t.split_whitespace()
            .find_map(|w| w.strip_prefix(&format!("{key}=")))
            .unwrap_or_else(|| panic!("no {key}= in scontrol show job {id}:\n{t}"))
            .to_string()
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            return;
        }
        for j in &self.jobs {
            let _ = Command::new("scancel").arg(j).output();
        }
        let mut logs: Vec<PathBuf> = std::fs::read_dir(&self.logs)
            .map(|d| d.flatten().map(|e| e.path()).collect())
            .unwrap_or_default();
        logs.sort();
        for p in logs {
            let t = std::fs::read_to_string(&p).unwrap_or_default();
            say!("---- {}\n{t}", p.display());
        }
    }
}

/// Each shard directory names shard `k` of [`SHARDS`], is `complete` and holds its runs.
fn assert_shards_complete(root: &Path, runs: u64) -> Vec<usize> {
    (0..SHARDS)
        .map(|k| {
            let dir = root.join(format!("shard-{k}"));
            let m = manifest(&dir);
            assert_eq!(
                m["shard"],
                serde_json::json!({"index": k, "count": SHARDS}),
                "{}: the manifest names another shard",
                dir.display()
            );
            assert_eq!(m["state"], "complete", "{}", dir.display());
            assert_eq!(m["spec"]["runs"], runs, "{}", dir.display());
            let n = journal_lines(&dir);
            assert_eq!(n, shard_runs(runs, k), "{}: journal lines", dir.display());
            n
        })
        .collect()
}

#[test]
fn the_slurm_example_shards_merges_and_resumes_a_preempted_task() {
    require_cluster();
    let t_all = Instant::now();
    let root = fresh_dir("slurm");
    let mut cluster = Cluster::new(&root);
    say!("working in {}", root.display());

    // (a) + (b): the spec says 10 runs; `--runs 40` passes through the script to the binary.
    let spec = write_spec(&root, "short.toml", &short_spec_toml(10, ""));
    let runs = RUNS.to_string();
    let reference_dir = root.join("reference");
    reference(&spec, &reference_dir, &["--runs", &runs]);

    let sharded = root.join("sharded");
    let t0 = Instant::now();
    let array = format!("0-{}", SHARDS - 1);
    let (job, o) = cluster.sbatch(&sharded, &array, true, &[s(&spec), "--runs", &runs]);
    assert!(
        o.status.success(),
        "sbatch --wait of job {job} (array {array}) exited {:?}: {}",
        o.status.code(),
        text(&o.stderr)
    );
    let counts = assert_shards_complete(&sharded, RUNS);
    say!(
        "job {job}: array {array} of deploy/slurm-campaign.sh ended in {:.1} s; runs per shard {counts:?}",
        t0.elapsed().as_secs_f64()
    );
    for k in 0..SHARDS {
        let log = cluster.log(&job, k);
        assert!(
            log.contains(&format!("shard {k}/{SHARDS}:")),
            "task {k}'s log does not report its shard:\n{log}"
        );
    }
    let merged = root.join("merged");
    merge(&sharded, &merged);
    assert_same_tables(&merged, &reference_dir, "4 Slurm shards merged");
    say!("merged == unsharded (summary.json, runs.csv byte for byte)");

    // (c): a task signalled mid-way, as on preemption.
    let long_spec = write_spec(&root, "long.toml", &short_spec_toml(RUNS_LONG, ""));
    let long_reference = root.join("long-reference");
    reference(&long_spec, &long_reference, &[]);
    let preempted = root.join("preempted");
    let t0 = Instant::now();
    let (job, _) = cluster.sbatch(&preempted, &array, false, &[s(&long_spec)]);
    say!("job {job}: array {array} submitted ({RUNS_LONG} runs)");

    // Signal a task that is flying (SIGNAL_AFTER runs in its journal, under half of its shard)
    // once no task of the array is pending: scancel of one task of an array that still has
    // pending tasks is answered "job can not be altered now" and retried seconds later, and a
    // retry would be a second SIGTERM, which forces the exit.
    let (k, at_signal) = loop {
        let lines: Vec<usize> = (0..SHARDS)
            .map(|k| journal_lines(&preempted.join(format!("shard-{k}"))))
            .collect();
        let flying = (0..SHARDS)
            .find(|&k| (SIGNAL_AFTER..shard_runs(RUNS_LONG, k) / 2).contains(&lines[k as usize]));
        if let Some(k) = flying {
            let states = cluster.task_states(&job);
            if states.len() == SHARDS as usize && states.iter().all(|(_, st)| st == "RUNNING") {
                let task = format!("{job}_{k}");
                // --full: the batch step itself gets the signal (the script exec's flightbench),
                // not only the job steps started by srun (there are none).
                let o = run("scancel", &["--signal=TERM", "--full", &task]);
                assert!(
                    o.status.success(),
                    "scancel --signal=TERM --full {task} exited {:?}: {}",
                    o.status.code(),
                    text(&o.stderr)
                );
                break (k, lines[k as usize]);
            }
        }
        assert!(
            lines
                .iter()
                .enumerate()
                .all(|(k, &n)| n < shard_runs(RUNS_LONG, k as u64) / 2),
            "job {job}: a task is past half of its shard ({lines:?} runs) and the array's tasks \
             are not all running ({:?}): this test needs the {SHARDS} one-CPU tasks to run at \
             once, as on the cluster of `{BRING_UP}`",
            cluster.task_states(&job)
        );
        assert!(
            t0.elapsed() < PATIENCE,
            "no task of job {job} wrote {SIGNAL_AFTER} runs within {PATIENCE:?}"
        );
        std::thread::sleep(Duration::from_millis(10));
    };
    let task = format!("{job}_{k}");
    let total_k = shard_runs(RUNS_LONG, k);
    say!(
        "scancel --signal=TERM --full {task} after {:.1} s, its journal at {at_signal} of {total_k} runs",
        t0.elapsed().as_secs_f64()
    );
    cluster.wait_gone(&job);
    say!("job {job} ended after {:.1} s", t0.elapsed().as_secs_f64());

    let dir_k = preempted.join(format!("shard-{k}"));
    let m = manifest(&dir_k);
    assert_eq!(m["state"], "interrupted", "{}", dir_k.display());
    assert_eq!(m["stopped_by"], "SIGTERM", "{}", dir_k.display());
    assert_eq!(m["shard"], serde_json::json!({"index": k, "count": SHARDS}));
    let partial = journal_lines(&dir_k);
    assert!(
        (at_signal..total_k).contains(&partial),
        "{}: {partial} journal lines after the signal (had {at_signal}, shard has {total_k})",
        dir_k.display()
    );
    // The binary's own exit code (143 = 128 + SIGTERM, signal 0): it handled the signal.
    assert_eq!(cluster.job_field(&task, "ExitCode"), "143:0", "task {task}");
    let log = cluster.log(&job, k);
    assert!(
        log.contains("stopped by SIGTERM"),
        "task {task}'s log does not say it was stopped:\n{log}"
    );
    let mut counts = Vec::new();
    for j in (0..SHARDS).filter(|&j| j != k) {
        let d = preempted.join(format!("shard-{j}"));
        assert_eq!(manifest(&d)["state"], "complete", "{}", d.display());
        assert_eq!(
            journal_lines(&d),
            shard_runs(RUNS_LONG, j),
            "{}",
            d.display()
        );
    }
    for j in 0..SHARDS {
        counts.push(journal_lines(&preempted.join(format!("shard-{j}"))));
    }
    say!("task {k}: manifest interrupted (SIGTERM), exit code 143, {partial} of {total_k} runs; runs per shard {counts:?}");

    // A one-task array counts one task: without --shard the binary would take shard 0/1, which
    // --resume refuses for a directory of shard k/4, leaving it as it was.
    let before = snapshot(&dir_k);
    let single = k.to_string();
    let (bad, o) = cluster.sbatch(&preempted, &single, true, &[s(&long_spec)]);
    assert!(
        !o.status.success(),
        "job {bad}: a resubmission without --shard was accepted"
    );
    assert!(
        before == snapshot(&dir_k),
        "job {bad}: the refused resubmission changed {}",
        dir_k.display()
    );
    let log = cluster.log(&bad, k);
    say!(
        "job {bad}: --array={k} without --shard refused: {}",
        log.lines()
            .find(|l| l.contains("error"))
            .unwrap_or("")
            .trim()
    );
    assert!(
        log.contains("error"),
        "job {bad}'s log names no error:\n{log}"
    );

    let t1 = Instant::now();
    let shard_arg = format!("{k}/{SHARDS}");
    let (again, o) = cluster.sbatch(
        &preempted,
        &single,
        true,
        &[s(&long_spec), "--shard", &shard_arg],
    );
    assert!(
        o.status.success(),
        "job {again} (--array={k} --shard {shard_arg}) exited {:?}: {}",
        o.status.code(),
        text(&o.stderr)
    );
    let log = cluster.log(&again, k);
    assert!(
        log.contains(&format!("{partial} already recorded")),
        "job {again} did not resume from the {partial} recorded runs:\n{log}"
    );
    let counts = assert_shards_complete(&preempted, RUNS_LONG);
    say!(
        "job {again}: --array={k} --shard {shard_arg} resumed {} runs in {:.1} s; runs per shard {counts:?}",
        total_k - partial,
        t1.elapsed().as_secs_f64()
    );
    let merged = root.join("preempted-merged");
    merge(&preempted, &merged);
    assert_same_tables(
        &merged,
        &long_reference,
        "4 Slurm shards, one preempted and resumed, merged",
    );
    say!(
        "merged == unsharded (summary.json, runs.csv byte for byte); whole test {:.1} s",
        t_all.elapsed().as_secs_f64()
    );
}
