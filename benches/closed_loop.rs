//! Closed-loop speed: one closed-loop derivative (plant + NCEA controller) and a full 30 s Herbst
//! case-1 run (6000 RK4 steps, all metrics, no logging), on the surrogate and on the TP-1538
//! F-16 tables (`f16-herbst-case1`). Target: ≤ 25 ms per run on one core, on either airframe.

use criterion::{criterion_group, criterion_main, Criterion};
use flightbench::sim::runner::{run, RunOptions};
use flightbench::sim::scenario::Scenario;
use flightbench::sim::System;
use std::hint::black_box;

fn closed_loop_benches(c: &mut Criterion) {
    let sc = Scenario::load("herbst-case1", &[]).expect("built-in scenario");
    let built = sc.build().expect("trim");
    let x0 = built.x0;
    c.bench_function("closed_loop_derivative", |b| {
        let mut dx = [0.0; 120];
        b.iter(|| {
            built
                .closed_loop
                .derivative(black_box(3.0), black_box(&x0), &mut dx);
            black_box(dx[0])
        })
    });
    let mut group = c.benchmark_group("scenario_run");
    group.sample_size(20);
    group.bench_function("herbst_case1_30s_metrics", |b| {
        b.iter(|| {
            black_box(
                run(&sc, &RunOptions::default(), &mut [])
                    .expect("run")
                    .metrics
                    .rmse_deg,
            )
        })
    });
    let f16 = Scenario::load("f16-herbst-case1", &[]).expect("built-in scenario");
    group.bench_function("f16_herbst_case1_30s_metrics", |b| {
        b.iter(|| {
            black_box(
                run(&f16, &RunOptions::default(), &mut [])
                    .expect("run")
                    .metrics
                    .rmse_deg,
            )
        })
    });
    group.finish();
}

criterion_group!(benches, closed_loop_benches);
criterion_main!(benches);
