//! Golden comparison cost: recording a 30 s Herbst run for comparison (run + in-memory MCAP +
//! read-back trace), comparing it with its golden, and the comparator alone on synthetic traces
//! of 10k and 20k samples (linear in trace length: the second is ≈ 2× the first).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use flightbench::golden::compare::compare_path;
use flightbench::golden::tolerance::PathTolerance;
use flightbench::golden::workflow::{check_against, load};
use flightbench::golden::{self, CheckOptions};
use flightbench::sim::scenario::Scenario;
use flightbench::telemetry::trace::Column;
use std::hint::black_box;
use std::sync::Arc;

fn golden_benches(c: &mut Criterion) {
    let sc = Scenario::load("herbst-case1", &[]).expect("built-in scenario");
    let rec = golden::record(&sc).expect("recording");
    let (g, trace, toml, mcap) = load(&golden::default_dir(), "herbst-case1").expect("golden");
    let mut group = c.benchmark_group("golden");
    group.sample_size(10);
    group.bench_function("record_herbst_case1", |b| {
        b.iter(|| black_box(golden::record(&sc).expect("recording").trace.columns.len()))
    });
    group.bench_function("compare_herbst_case1", |b| {
        b.iter(|| {
            let out = check_against(
                &g,
                &trace,
                toml.clone(),
                mcap.clone(),
                &rec,
                CheckOptions::default(),
            )
            .expect("check");
            black_box(out.comparison.compared_samples)
        })
    });
    group.finish();

    let tol = PathTolerance {
        abs: 1e-6,
        rel: 1e-6,
        lag_s: 0.005,
        lead_s: 0.005,
        ignore: false,
        single: false,
    };
    let mut group = c.benchmark_group("compare_path");
    for n in [10_000usize, 20_000] {
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.005).collect();
        let v: Vec<f64> = t.iter().map(|x| x.sin()).collect();
        let col = Column {
            t_s: Arc::new(t),
            values: v,
        };
        group.bench_with_input(BenchmarkId::from_parameter(n), &col, |b, col| {
            b.iter(|| black_box(compare_path("/x.v", col, col, &tol).is_none()))
        });
    }
    group.finish();
}

criterion_group!(benches, golden_benches);
criterion_main!(benches);
