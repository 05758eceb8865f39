//! Plant speed: one derivative evaluation and one RK4 step (targets: ≤ 1 µs and ≤ 5 µs on a
//! 2-core CI-class machine; see README), on the surrogate and on the TP-1538 F-16 tables, and one
//! table build-up lookup (MODEL.md §4.6; allocation-free, checked by `tests/tables.rs`).

use criterion::{criterion_group, criterion_main, Criterion};
use flightbench::model::{trim, Airframe, Plant, TrimRequest};
use flightbench::sim::{rk4_step, OpenLoop};
use std::hint::black_box;

fn plant_benches(c: &mut Criterion) {
    for (name, af) in [
        ("", Airframe::builtin()),
        (
            "_f16",
            Airframe::load("f16-tp1538", None).expect("built-in airframe"),
        ),
    ] {
        bench_airframe(c, name, af);
    }
}

fn bench_airframe(c: &mut Criterion, suffix: &str, airframe: Airframe) {
    let plant = Plant::new(airframe);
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
    if suffix == "_f16" {
        let tr = flightbench::model::aero::Trig::new(x.alpha, x.beta);
        c.bench_function("table_buildup_lookup", |b| {
            b.iter(|| {
                black_box(plant.airframe.aerodynamics(
                    black_box(&tr),
                    x.vt,
                    x.p,
                    x.q,
                    x.r,
                    [x.delta[0], x.delta[1], x.delta[2]],
                ))
            })
        });
    }
    c.bench_function(&format!("plant_derivative{suffix}"), |b| {
        b.iter(|| black_box(plant.evaluate(black_box(&x), black_box(&u))))
    });
    let sys = OpenLoop {
        plant: plant.clone(),
        input: move |_t| u,
    };
    let x0 = x.to_array();
    c.bench_function(&format!("plant_rk4_step{suffix}"), |b| {
        b.iter(|| {
            let mut xs = black_box(x0);
            rk4_step(&sys, 0.0, &mut xs, 0.005);
            black_box(xs)
        })
    });
}

criterion_group!(benches, plant_benches);
criterion_main!(benches);
