//! Cost of full telemetry: a 30 s Herbst case-1 run (6000 RK4 steps) without logging, and with
//! every channel of every step logged to MCAP (zstd chunks): with the chunks compressed on a
//! second thread as `flightbench run --mcap` does, into memory and into a file; all on the
//! simulating thread as in campaigns; and, for comparison, zstd level 1 with its own match
//! parameters, level 3, and 4 MiB chunks. Targets: logged ≤ 3× the unlogged run with a second
//! core; file ≤ 9 MB (the sizes are printed once).

use criterion::{criterion_group, criterion_main, Criterion};
use flightbench::sim::runner::{run, RunOptions};
use flightbench::sim::scenario::Scenario;
use flightbench::telemetry::{McapOptions, McapSink, Provenance, RunEnd};
use std::hint::black_box;
use std::io::Cursor;

fn logged_to_memory(sc: &Scenario, prov: &Provenance, options: McapOptions) -> usize {
    let mut sink =
        McapSink::new(Cursor::new(Vec::with_capacity(8 << 20)), sc, prov, options).expect("sink");
    let result = run(sc, &RunOptions::default(), &mut [&mut sink]).expect("run");
    let (_, out) = sink
        .finish_into_inner(&RunEnd::of(&result))
        .expect("finish");
    out.into_inner().len()
}

fn telemetry_benches(c: &mut Criterion) {
    let sc = Scenario::load("herbst-case1", &[]).expect("built-in scenario");
    let prov = Provenance::of_scenario(&sc);
    let threaded = McapOptions::default();
    let single = threaded.single_threaded();
    // zstd level 1 as zstd sets it (6-byte minimum match, 2^13 hash table).
    let plain_level1 = threaded.with_zstd_parameters(0, 0);
    let level3 = plain_level1.with_compression_level(3);
    // The chunk size before 512 KiB: chunks larger than zstd's level-1 window.
    let large_chunks = threaded.with_chunk_size(4 << 20);
    // The opt-in decimated log (`run --mcap-every 20`): per-step topics at 10 Hz.
    let every20 = threaded.with_log_every_steps(20);
    for (what, options) in [
        ("default", threaded),
        ("zstd level 1 as zstd sets it", plain_level1),
        ("zstd level 3", level3),
        ("4 MiB chunks", large_chunks),
    ] {
        let size = logged_to_memory(&sc, &prov, options);
        eprintln!(
            "telemetry: herbst-case1 30 s file size, {what}: {size} bytes ({:.2} MB)",
            size as f64 / 1e6
        );
    }
    let mut group = c.benchmark_group("telemetry");
    group.sample_size(10);
    group.bench_function("herbst_case1_30s_unlogged", |b| {
        b.iter(|| {
            black_box(
                run(&sc, &RunOptions::default(), &mut [])
                    .expect("run")
                    .steps,
            )
        })
    });
    for (name, options) in [
        ("herbst_case1_30s_mcap_memory", threaded),
        ("herbst_case1_30s_mcap_memory_single_thread", single),
        (
            "herbst_case1_30s_mcap_memory_zstd_level1_plain",
            plain_level1,
        ),
        ("herbst_case1_30s_mcap_memory_zstd_level3", level3),
        ("herbst_case1_30s_mcap_memory_4mib_chunks", large_chunks),
        ("herbst_case1_30s_mcap_memory_every_20_steps", every20),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| black_box(logged_to_memory(&sc, &prov, options)))
        });
    }
    let dir = std::env::temp_dir().join(format!("flightbench-bench-{}", std::process::id()));
    let path = dir.join("herbst-case1.mcap");
    group.bench_function("herbst_case1_30s_mcap_file", |b| {
        b.iter(|| {
            let mut sink = McapSink::create(&path, true, &sc, &prov, threaded).expect("sink");
            let result = run(&sc, &RunOptions::default(), &mut [&mut sink]).expect("run");
            black_box(sink.finish_file(&RunEnd::of(&result)).expect("finish"))
        })
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, telemetry_benches);
criterion_main!(benches);
