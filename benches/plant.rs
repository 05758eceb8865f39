//! Plant speed: one derivative evaluation and one RK4 step (targets: ≤ 1 µs and ≤ 5 µs on a
//! 2-core CI-class machine; see README).

use criterion::{criterion_group, criterion_main, Criterion};
use flightbench::model::{trim, Airframe, Plant, TrimRequest};
use flightbench::sim::{rk4_step, OpenLoop};
use std::hint::black_box;

fn plant_benches(c: &mut Criterion) {
    let plant = Plant::new(Airframe::builtin());
    let t = trim(&plant, &TrimRequest::default()).expect("trim");
    // A generic (non-trim) state so no branch is trivially zero.
    let mut x = t.state;
    x.alpha += 0.05;
    x.beta = 0.03;
    x.p = 0.1;
    x.q = 0.05;
    x.r = -0.02;
    x.eta = [0.01, -0.02, 0.003, 0.004, -0.001];
    let u = t.input();
    c.bench_function("plant_derivative", |b| {
        b.iter(|| black_box(plant.evaluate(black_box(&x), black_box(&u))))
    });
    let sys = OpenLoop {
        plant: plant.clone(),
        input: move |_t| u,
    };
    let x0 = x.to_array();
    c.bench_function("plant_rk4_step", |b| {
        b.iter(|| {
            let mut xs = black_box(x0);
            rk4_step(&sys, 0.0, &mut xs, 0.005);
            black_box(xs)
        })
    });
}

criterion_group!(benches, plant_benches);
criterion_main!(benches);
