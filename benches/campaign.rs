//! Campaign throughput: the default nightly campaign (full 30 s Herbst case 1 runs, every
//! dispersion) cut to 16 runs, summary only, on 1 and 2 worker threads, and with the worst run
//! retained as MCAP (flown again with the MCAP sink attached), and without the trace store
//! (`traces.bin`, every run's decimated trace, and the report's envelopes drawn from it).
//! Targets (issue "Monte Carlo campaigns"): 1000 runs ≤ 30 s on 2 cores, speed-up ≥ 1.8× from 1
//! to 2 threads, retention of the worst 10 adding ≤ 10 %; the trace store adding ≤ 15 % (its
//! cost is per run — a sink sampling 17 signals — plus the envelopes of the report, both
//! linear in the run count, so the ratio at 16 runs is the ratio at 1000).

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use flightbench::campaign::run_campaign;
use flightbench::campaign::runner::{NoProgress, RunOptions};
use flightbench::campaign::{Campaign, McapRetainer, DEFAULT_SPEC_TOML};
use std::hint::black_box;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

const RUNS: u64 = 16;

fn spec(retention: &str) -> Campaign {
    let text = DEFAULT_SPEC_TOML
        .replacen("runs = 500", &format!("runs = {RUNS}"), 1)
        .replacen(
            "[retention]\npolicy = \"worst-k\"\nk = 10\nmetric = \"rmse_deg\"\n",
            &format!("[retention]\n{retention}\n"),
            1,
        );
    Campaign::from_toml_str("bench.toml", &text, None).expect("bench spec")
}

static DIRS: AtomicU64 = AtomicU64::new(0);

fn fresh_dir() -> PathBuf {
    let n = DIRS.fetch_add(1, Ordering::Relaxed);
    let d = std::env::temp_dir().join(format!("flightbench-bench-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn campaign_benches(c: &mut Criterion) {
    let summary_only = spec("policy = \"none\"");
    let worst1 = spec("policy = \"worst-k\"\nk = 1\nmetric = \"rmse_deg\"");
    let mut group = c.benchmark_group("campaign");
    group.sample_size(10);
    group.throughput(Throughput::Elements(RUNS));
    for (name, campaign, threads, skip_traces) in [
        ("nightly16_summary_1_thread", &summary_only, 1, false),
        ("nightly16_summary_2_threads", &summary_only, 2, false),
        (
            "nightly16_summary_2_threads_no_traces",
            &summary_only,
            2,
            true,
        ),
        ("nightly16_worst1_mcap_2_threads", &worst1, 2, false),
    ] {
        group.bench_function(name, |b| {
            b.iter_batched(
                fresh_dir,
                |dir| {
                    let opts = RunOptions::default()
                        .threads(threads)
                        .skip_traces(skip_traces);
                    let o = run_campaign(campaign, &dir, &opts, &mut NoProgress, &McapRetainer)
                        .expect("campaign");
                    let _ = std::fs::remove_dir_all(&dir);
                    black_box(o.summary.passed)
                },
                BatchSize::PerIteration,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, campaign_benches);
criterion_main!(benches);
