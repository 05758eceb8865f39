//! Cost of full telemetry: a 30 s Herbst case-1 run (6000 RK4 steps) without logging, and with
//! every channel of every step logged to MCAP (zstd chunks): on the simulating thread as in
//! campaigns and `flightbench run --mcap`, into memory and into a file; with the whole sink on a
//! second thread (`McapSink::in_background`); and, for comparison, with one zstd worker thread
//! and with 4 MiB chunks. Targets: logged ≤ 3× the unlogged run (a second core may help); file
//! ≤ 9 MB (the size is printed once).

use criterion::{criterion_group, criterion_main, Criterion};
use flightbench::sim::runner::run_scenario;
use flightbench::sim::scenario::Scenario;
use flightbench::telemetry::{McapOptions, McapSink, Provenance, RunEnd};
use std::hint::black_box;
use std::io::Cursor;

fn logged_to_memory(sc: &Scenario, prov: &Provenance, options: McapOptions) -> usize {
    let mut sink =
        McapSink::new(Cursor::new(Vec::with_capacity(8 << 20)), sc, prov, options).expect("sink");
    let result = run_scenario(sc, &mut [&mut sink]).expect("run");
    let (_, out) = sink
        .finish_into_inner(&RunEnd::of(&result))
        .expect("finish");
    out.into_inner().len()
}

fn telemetry_benches(c: &mut Criterion) {
    let sc = Scenario::load("herbst-case1", &[]).expect("built-in scenario");
    let prov = Provenance::of_scenario(&sc);
    let single = McapOptions {
        compression_threads: 0,
        ..McapOptions::default()
    };
    let size = logged_to_memory(&sc, &prov, single);
    eprintln!(
        "telemetry: herbst-case1 30 s file size {size} bytes ({:.2} MB)",
        size as f64 / 1e6
    );
    let mut group = c.benchmark_group("telemetry");
    group.sample_size(10);
    group.bench_function("herbst_case1_30s_unlogged", |b| {
        b.iter(|| black_box(run_scenario(&sc, &mut []).expect("run").steps))
    });
    group.bench_function("herbst_case1_30s_mcap_memory", |b| {
        b.iter(|| black_box(logged_to_memory(&sc, &prov, single)))
    });
    group.bench_function("herbst_case1_30s_mcap_memory_background", |b| {
        b.iter(|| {
            let sink = McapSink::new(Cursor::new(Vec::with_capacity(8 << 20)), &sc, &prov, single)
                .expect("sink");
            let mut bg = sink.in_background().expect("thread");
            let result = run_scenario(&sc, &mut [&mut bg]).expect("run");
            let (_, out) = bg
                .join()
                .expect("join")
                .finish_into_inner(&RunEnd::of(&result))
                .expect("finish");
            black_box(out.into_inner().len())
        })
    });
    let worker = McapOptions {
        compression_threads: 1,
        ..McapOptions::default()
    };
    group.bench_function("herbst_case1_30s_mcap_memory_compression_thread", |b| {
        b.iter(|| black_box(logged_to_memory(&sc, &prov, worker)))
    });
    // The chunk size before 512 KiB: chunks larger than zstd's level-1 window.
    let large_chunks = McapOptions {
        chunk_size: 4 << 20,
        ..single
    };
    group.bench_function("herbst_case1_30s_mcap_memory_4mib_chunks", |b| {
        b.iter(|| black_box(logged_to_memory(&sc, &prov, large_chunks)))
    });
    // The opt-in decimated log (`run --mcap-every 20`): per-step topics at 10 Hz.
    let every20 = McapOptions {
        log_every_steps: 20,
        ..single
    };
    group.bench_function("herbst_case1_30s_mcap_memory_every_20_steps", |b| {
        b.iter(|| black_box(logged_to_memory(&sc, &prov, every20)))
    });
    let dir = std::env::temp_dir().join(format!("flightbench-bench-{}", std::process::id()));
    let path = dir.join("herbst-case1.mcap");
    group.bench_function("herbst_case1_30s_mcap_file", |b| {
        b.iter(|| {
            let mut sink = McapSink::create(&path, true, &sc, &prov, single).expect("sink");
            let result = run_scenario(&sc, &mut [&mut sink]).expect("run");
            black_box(sink.finish_file(&RunEnd::of(&result)).expect("finish"))
        })
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, telemetry_benches);
criterion_main!(benches);
