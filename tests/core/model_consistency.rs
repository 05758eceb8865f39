//! The controller's model (MODEL.md §2.6, §3.2–3.3, §5.1) against the plant: finite-difference
//! Jacobians and the exact decomposition of the plant's sigma and rate rows.

use crate::common;
use common::*;
use flightbench::control::regressors::{self, moment_to_rate, Measured};
use flightbench::model::plant::euler_to_quat;
use flightbench::model::{propulsion, Airframe, Plant, PlantInput, PlantState, Uncertainty};
use nalgebra::{SVector, Vector2, Vector3};

fn random_case(rng: &mut Rng) -> (Plant, PlantState, PlantInput) {
    let dc = Uncertainty {
        d_cx: rng.range(-0.05, 0.05),
        d_cy: rng.range(-0.05, 0.05),
        d_cz: rng.range(-0.3, 0.3),
        d_cl: rng.range(-0.01, 0.01),
        d_cm: rng.range(-0.1, 0.1),
        d_cn: rng.range(-0.01, 0.01),
    };
    let plant = plant_with(dc);
    let af = &plant.airframe;
    let mut delta = [0.0; 7];
    for (i, d) in delta.iter_mut().enumerate() {
        *d = rng.range(-1.0, 1.0) * af.act_mag_limit[i];
    }
    let mut eta = [0.0; 5];
    for e in eta.iter_mut() {
        *e = rng.range(-0.1, 0.1);
    }
    let x = PlantState {
        vt: rng.range(45.0, 200.0),
        alpha: rng.range(-5.0, 85.0).to_radians(),
        beta: rng.range(-20.0, 20.0).to_radians(),
        p: rng.range(-1.5, 1.5),
        q: rng.range(-1.0, 1.0),
        r: rng.range(-1.0, 1.0),
        quat: euler_to_quat(
            rng.range(-3.0, 3.0),
            rng.range(-1.5, 1.5),
            rng.range(-3.0, 3.0),
        ),
        h: rng.range(1000.0, 9000.0),
        eta,
        delta,
        ..PlantState::default()
    };
    let u = PlantInput {
        u_c: delta,
        thrust_n: rng.range(6700.0, 55000.0),
    };
    (plant, x, u)
}

fn measured(x: &PlantState, u: &PlantInput) -> Measured {
    Measured::of_plant(x, u.thrust_n)
}

/// §2.6: `sigma_dot = f1 + W1 eta + G1 omega_bar + D1 theta1` exactly, and
/// `omega_dot = f2 + W2 eta + G2 delta + D2 theta2 + [rs, 0, −ps]ᵀ (D1 theta1)_1 + R_TV`, where
/// R_TV is the exact-minus-linear nozzle moment through the rate equations. These are the only
/// two unmodelled terms.
#[test]
fn plant_rows_decompose_exactly_into_the_controller_model() {
    let mut rng = Rng(2021);
    let mut worst = (0.0f64, 0.0f64);
    for _ in 0..500 {
        let (plant, x, u) = random_case(&mut rng);
        let ev = plant.evaluate(&x, &u);
        let mf = regressors::evaluate(&plant.airframe, &measured(&x, &u));
        let eta = SVector::<f64, 5>::from_column_slice(&x.eta);
        let theta1 = plant.uncertainty.theta1();
        let theta2 = plant.uncertainty.theta2();
        let [ps, qs, rs] = ev.omega_s;
        let g1_omega_bar = Vector2::new(qs, -rs);
        let sigma_model = mf.f1 + mf.w1 * eta + g1_omega_bar + mf.d1 * theta1;
        let sigma_plant = Vector2::new(ev.dx.alpha, ev.dx.beta);
        let d1t = (mf.d1 * theta1)[0];
        let af = &plant.airframe;
        let [_, _, _, dyl, dyr, dzl, dzr] = x.delta;
        let exact = propulsion::exact(af, u.thrust_n, dyl, dyr, dzl, dzr).moment;
        let linear = propulsion::linear(af, u.thrust_n, dyl, dyr, dzl, dzr).moment;
        let r_tv = moment_to_rate(af, x.alpha, &(exact - linear));
        let delta = SVector::<f64, 7>::from_column_slice(&x.delta);
        let omega_model = mf.f2
            + mf.w2 * eta
            + mf.g2 * delta
            + mf.d2 * theta2
            + Vector3::new(rs, 0.0, -ps) * d1t
            + r_tv;
        let omega_plant = Vector3::from(ev.omega_s_dot);
        let es = (sigma_model - sigma_plant).amax();
        let eo = (omega_model - omega_plant).amax();
        assert!(es < 1e-9, "sigma rows differ by {es:e} at {x:?}");
        assert!(eo < 1e-9, "rate rows differ by {eo:e} at {x:?}");
        worst = (worst.0.max(es), worst.1.max(eo));
    }
    assert!(
        worst.0 < 1e-11 && worst.1 < 1e-10,
        "worst residuals {worst:?}"
    );
}

/// The unmodelled terms really matter at general states, so the test above is discriminating.
#[test]
fn declared_unmodelled_terms_are_significant_in_general() {
    let mut rng = Rng(7);
    let mut biggest = 0.0f64;
    for _ in 0..100 {
        let (plant, x, u) = random_case(&mut rng);
        let af = &plant.airframe;
        let [_, _, _, dyl, dyr, dzl, dzr] = x.delta;
        let exact = propulsion::exact(af, u.thrust_n, dyl, dyr, dzl, dzr).moment;
        let linear = propulsion::linear(af, u.thrust_n, dyl, dyr, dzl, dzr).moment;
        biggest = biggest.max(moment_to_rate(af, x.alpha, &(exact - linear)).amax());
    }
    assert!(biggest > 1e-3, "R_TV max {biggest:e}");
}

fn rate_rows(plant: &Plant, x: &PlantState, u: &PlantInput) -> Vector3<f64> {
    Vector3::from(plant.evaluate(x, u).omega_s_dot)
}

/// G2 (§3.2–3.3) equals the numerical Jacobian d(ps_dot, qs_dot, rs_dot)/d(delta) of the plant at
/// delta = 0 (at p = r = 0, where the rs·alpha_dot coupling of control-surface forces vanishes).
#[test]
fn g2_equals_finite_difference_jacobian_at_zero_deflection() {
    let plant = Plant::new(Airframe::builtin());
    for (alpha_deg, beta_deg, thrust) in [
        (7.5, 0.0, 7258.0),
        (25.0, 5.0, 30000.0),
        (52.0, -3.0, 45000.0),
        (70.0, 2.0, 45000.0),
    ] {
        let x = PlantState {
            vt: 110.0,
            alpha: f64::to_radians(alpha_deg),
            beta: f64::to_radians(beta_deg),
            q: 0.1,
            quat: euler_to_quat(0.1, 0.2, 0.0),
            h: 5000.0,
            ..PlantState::default()
        };
        let u = PlantInput {
            u_c: [0.0; 7],
            thrust_n: thrust,
        };
        let mf = regressors::evaluate(&plant.airframe, &measured(&x, &u));
        for j in 0..7 {
            let step = 1e-6;
            let mut xp = x;
            let mut xm = x;
            xp.delta[j] += step;
            xm.delta[j] -= step;
            let col = (rate_rows(&plant, &xp, &u) - rate_rows(&plant, &xm, &u)) / (2.0 * step);
            let g = mf.g2.column(j).into_owned();
            let scale = g.amax();
            assert!(scale > 0.0);
            for i in 0..3 {
                let tol = 1e-6 * scale;
                assert!(
                    (col[i] - g[i]).abs() <= tol,
                    "alpha {alpha_deg}: G2[{i},{j}] = {:.9e}, finite difference {:.9e}",
                    g[i],
                    col[i]
                );
            }
        }
    }
}

/// W1, W2 (§5.1) equal d(sigma_dot)/d(eta), d(omega_dot)/d(eta); D1 = d(sigma_dot)/d(theta1);
/// D2 = d(omega_dot)/d(theta2) — finite differences through the plant at random states.
#[test]
fn regressors_equal_plant_sensitivities() {
    let mut rng = Rng(99);
    for _ in 0..100 {
        let (plant, x, u) = random_case(&mut rng);
        let mf = regressors::evaluate(&plant.airframe, &measured(&x, &u));
        let rows = |p: &Plant, s: &PlantState| {
            let e = p.evaluate(s, &u);
            [
                e.dx.alpha,
                e.dx.beta,
                e.omega_s_dot[0],
                e.omega_s_dot[1],
                e.omega_s_dot[2],
            ]
        };
        let h = 1e-6;
        for j in 0..5 {
            let (mut xp, mut xm) = (x, x);
            xp.eta[j] += h;
            xm.eta[j] -= h;
            let (rp, rm) = (rows(&plant, &xp), rows(&plant, &xm));
            for i in 0..5 {
                let fd = (rp[i] - rm[i]) / (2.0 * h);
                let w = if i < 2 {
                    mf.w1[(i, j)]
                } else {
                    mf.w2[(i - 2, j)]
                };
                assert!(
                    (fd - w).abs() <= 1e-6 * w.abs().max(1.0),
                    "W[{i},{j}] {w:e} vs {fd:e}"
                );
            }
        }
        for j in 0..3 {
            let (mut pp, mut pm) = (plant.clone(), plant.clone());
            let bump = |p: &mut Plant, d: f64| match j {
                0 => p.uncertainty.d_cx += d,
                1 => p.uncertainty.d_cy += d,
                _ => p.uncertainty.d_cz += d,
            };
            bump(&mut pp, h);
            bump(&mut pm, -h);
            let (rp, rm) = (rows(&pp, &x), rows(&pm, &x));
            for i in 0..2 {
                let fd = (rp[i] - rm[i]) / (2.0 * h);
                let d = mf.d1[(i, j)];
                assert!(
                    (fd - d).abs() <= 1e-6 * d.abs().max(1.0),
                    "D1[{i},{j}] {d:e} vs {fd:e}"
                );
            }
            let (mut pp, mut pm) = (plant.clone(), plant.clone());
            let bump2 = |p: &mut Plant, d: f64| match j {
                0 => p.uncertainty.d_cl += d,
                1 => p.uncertainty.d_cm += d,
                _ => p.uncertainty.d_cn += d,
            };
            bump2(&mut pp, h);
            bump2(&mut pm, -h);
            let (rp, rm) = (rows(&pp, &x), rows(&pm, &x));
            for i in 0..3 {
                let fd = (rp[i + 2] - rm[i + 2]) / (2.0 * h);
                let d = mf.d2[(i, j)];
                assert!(
                    (fd - d).abs() <= 1e-6 * d.abs().max(1.0),
                    "D2[{i},{j}] {d:e} vs {fd:e}"
                );
            }
        }
    }
}

/// dD/dalpha, dD/dbeta of §5.1 against finite differences of D (Qbar, Vt fixed).
#[test]
fn d_partial_derivatives_match_finite_differences() {
    let mut rng = Rng(5);
    for _ in 0..50 {
        let (plant, x, u) = random_case(&mut rng);
        let m = measured(&x, &u);
        let mf = regressors::evaluate(&plant.airframe, &m);
        let h = 1e-7;
        let at = |da: f64, db: f64| {
            let mut mm = m;
            mm.alpha += da;
            mm.beta += db;
            regressors::evaluate(&plant.airframe, &mm)
        };
        let (ap, am) = (at(h, 0.0), at(-h, 0.0));
        let (bp, bm) = (at(0.0, h), at(0.0, -h));
        let d1a = (ap.d1 - am.d1) / (2.0 * h);
        let d1b = (bp.d1 - bm.d1) / (2.0 * h);
        let d2a = (ap.d2 - am.d2) / (2.0 * h);
        let d2b = (bp.d2 - bm.d2) / (2.0 * h);
        let s1 = mf.d1.amax();
        let s2 = mf.d2.amax();
        assert!((d1a - mf.dd1_dalpha).amax() < 1e-6 * s1, "dD1/dalpha");
        assert!((d1b - mf.dd1_dbeta).amax() < 1e-6 * s1, "dD1/dbeta");
        assert!((d2a - mf.dd2_dalpha).amax() < 1e-6 * s2, "dD2/dalpha");
        assert!(d2b.amax() < 1e-6 * s2, "dD2/dbeta must be 0");
    }
}
