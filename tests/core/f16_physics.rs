//! The NASA TP-1538 F-16 airframe (`f16-tp1538`, table build-up of MODEL.md §4.6) as a plant:
//! control derivatives against finite differences, the plant's rows against the controller's
//! model (§2.6, §5.1), trim (§6) and its envelope, open-loop dynamics against the linearisation,
//! and exact symmetry in symmetric flight, open and closed loop.

use crate::common;
use common::*;
use flightbench::control::regressors::{self, moment_to_rate, Measured};
use flightbench::model::aero::Trig;
use flightbench::model::plant::euler_to_quat;
use flightbench::model::{
    propulsion, trim, Airframe, Plant, PlantInput, PlantState, TrimError, TrimRequest, Uncertainty,
};
use flightbench::sim::closed_loop::Frame;
use flightbench::sim::scenario::Scenario;
use flightbench::sim::{simulate, steps_for, OpenLoop};
use nalgebra::{Complex, DMatrix, SMatrix, SVector, Vector2, Vector3};

const DEG: f64 = std::f64::consts::PI / 180.0;

fn f16() -> Airframe {
    Airframe::load("f16-tp1538", None).unwrap()
}

/// Is `x` [deg] at least `margin` away from every δh breakpoint of the data?
fn inside_dh_segment(x_deg: f64, margin: f64) -> bool {
    [-25.0, -10.0, 0.0, 10.0, 25.0]
        .iter()
        .all(|b| (x_deg - b).abs() > margin)
}

// ---------------------------------------------------------------------------------------------
// Control derivatives.

/// MODEL.md §4.6, §3.3: the seam's control derivatives `∂C/∂[da, de, dr]` (the surface columns
/// of G2) are the derivatives of the table interpolant — equal to central finite differences of
/// `total` inside a δh segment (de = −5.3°, +13°, −18°), and at the breakpoint de = 0 equal to
/// the right-hand difference (and not the left-hand one, which differs there).
#[test]
fn control_derivatives_equal_finite_differences_of_the_tables() {
    let af = f16();
    let h = 1e-6;
    let names = ["cx", "cy", "cz", "cl", "cm", "cn"];
    let eval = |a: f64, b: f64, s: [f64; 3]| {
        let tr = Trig::new(a * DEG, b * DEG);
        af.aerodynamics(&tr, 120.0, 0.2, -0.1, 0.15, s)
    };
    for (a, b, de_deg) in [
        (7.3, 0.0, -5.3),
        (12.0, 3.7, -5.3),
        (33.0, -8.2, 13.0),
        (47.5, 11.0, -18.0),
        (72.0, -4.4, 21.0),
    ] {
        let s0 = [4.0 * DEG, de_deg * DEG, -7.0 * DEG];
        let e = eval(a, b, s0);
        let rows = e.control.rows();
        for j in 0..3 {
            let (mut sp, mut sm) = (s0, s0);
            sp[j] += h;
            sm[j] -= h;
            let (tp, tm) = (eval(a, b, sp).total, eval(a, b, sm).total);
            for i in 0..6 {
                let fd = (tp[i] - tm[i]) / (2.0 * h);
                assert_rel(
                    &format!(
                        "alpha {a} beta {b} de {de_deg}: d{}/d{}",
                        names[i],
                        ["da", "de", "dr"][j]
                    ),
                    rows[i][j],
                    fd,
                    1e-7,
                    1e-9,
                );
            }
        }
        // The elevator really acts on cx, cz, cm (and, off β = 0, on cl, cn).
        assert!(rows[4][1] != 0.0 && rows[2][1] != 0.0 && rows[0][1] != 0.0);
    }
    // At the δh breakpoint 0: the right-hand (segment 0..10°) slope.
    let mut kinks = 0;
    for (a, b) in [(7.5, 0.0), (20.0, 5.0), (40.0, -6.0)] {
        let s0 = [0.0, 0.0, 0.0];
        let e = eval(a, b, s0);
        let (tp, t0, tm) = (
            eval(a, b, [0.0, h, 0.0]).total,
            e.total,
            eval(a, b, [0.0, -h, 0.0]).total,
        );
        for i in 0..6 {
            let right = (tp[i] - t0[i]) / h;
            let left = (t0[i] - tm[i]) / h;
            assert_rel(
                &format!("alpha {a}: d{}/dde at de = 0 (right-hand)", names[i]),
                e.control.rows()[i][1],
                right,
                1e-6,
                1e-8,
            );
            if (left - right).abs() > 1e-3 * right.abs().max(1e-3) {
                kinks += 1;
            }
        }
    }
    assert!(
        kinks >= 3,
        "the slope should jump at de = 0 ({kinks} jumps)"
    );
}

// ---------------------------------------------------------------------------------------------
// Plant against the controller's model.

fn measured(x: &PlantState, u: &PlantInput) -> Measured {
    Measured::of_plant(x, u.thrust_n)
}

fn random_f16_case(af: &Airframe, rng: &mut Rng) -> (Plant, PlantState, PlantInput) {
    let dc = Uncertainty {
        d_cx: rng.range(-0.05, 0.05),
        d_cy: rng.range(-0.05, 0.05),
        d_cz: rng.range(-0.3, 0.3),
        d_cl: rng.range(-0.01, 0.01),
        d_cm: rng.range(-0.1, 0.1),
        d_cn: rng.range(-0.01, 0.01),
    };
    let plant = Plant::with_uncertainty(af.clone(), dc);
    let mut delta = [0.0; 7];
    for (i, d) in delta.iter_mut().enumerate() {
        *d = rng.range(-1.0, 1.0) * af.act_mag_limit[i];
    }
    // Surface deflections inside a δh segment (the derivative is two-sided there).
    while !inside_dh_segment(delta[1] / DEG, 0.5) {
        delta[1] = rng.range(-1.0, 1.0) * af.act_mag_limit[1];
    }
    let mut eta = [0.0; 5];
    for e in eta.iter_mut() {
        *e = rng.range(-0.1, 0.1);
    }
    let x = PlantState {
        vt: rng.range(50.0, 200.0),
        alpha: rng.range(5.0, 80.0) * DEG,
        beta: rng.range(-10.0, 10.0) * DEG,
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
        thrust_n: rng.range(af.thrust_min_n, af.thrust_max_n),
    };
    (plant, x, u)
}

/// MODEL.md §2.6, §5.1 on the F-16 tables (§4.6): the plant's rows decompose exactly into the
/// controller's model, `sigma_dot = f1 + W1 eta + G1 omega_bar + D1 theta1` and
/// `omega_dot = f2 + W2 eta + G2 delta + D2 theta2 + [rs, 0, −ps]ᵀ (D1 theta1)_1 + R_TV`, at
/// seeded random states (alpha 5–80°, beta ±10°, nonzero rates, deflections inside δh
/// segments, nonzero eta and uncertainty): f2 is built from the drift `bar` and G2 from the
/// tables' control derivatives at the measured deflections, so `bar + G2 δ` is the table value.
#[test]
fn plant_rows_decompose_exactly_into_the_controller_model_on_the_f16() {
    let af = f16();
    let mut rng = Rng(1538);
    let mut worst = (0.0f64, 0.0f64);
    let mut surface_share = 0.0f64;
    for _ in 0..400 {
        let (plant, x, u) = random_f16_case(&af, &mut rng);
        let ev = plant.evaluate(&x, &u);
        assert!(ev.aero.exit.inside(), "{}", ev.aero.exit.describe());
        let mf = regressors::evaluate(&plant.airframe, &measured(&x, &u));
        let eta = SVector::<f64, 5>::from_column_slice(&x.eta);
        let theta1 = plant.uncertainty.theta1();
        let theta2 = plant.uncertainty.theta2();
        let [ps, qs, rs] = ev.omega_s;
        let g1_omega_bar = Vector2::new(qs, -rs);
        let terms1 = [mf.f1, mf.w1 * eta, g1_omega_bar, mf.d1 * theta1];
        let sigma_model: Vector2<f64> = terms1.iter().sum();
        let sigma_plant = Vector2::new(ev.dx.alpha, ev.dx.beta);
        let d1t = (mf.d1 * theta1)[0];
        let [_, _, _, dyl, dyr, dzl, dzr] = x.delta;
        let exact = propulsion::exact(&af, u.thrust_n, dyl, dyr, dzl, dzr).moment;
        let linear = propulsion::linear(&af, u.thrust_n, dyl, dyr, dzl, dzr).moment;
        let r_tv = moment_to_rate(&af, x.alpha, &(exact - linear));
        let delta = SVector::<f64, 7>::from_column_slice(&x.delta);
        let terms2 = [
            mf.f2,
            mf.w2 * eta,
            mf.g2 * delta,
            mf.d2 * theta2,
            Vector3::new(rs, 0.0, -ps) * d1t,
            r_tv,
        ];
        let omega_model: Vector3<f64> = terms2.iter().sum();
        let omega_plant = Vector3::from(ev.omega_s_dot);
        let scale1 = terms1.iter().map(|t| t.amax()).fold(1.0, f64::max);
        let scale2 = terms2.iter().map(|t| t.amax()).fold(1.0, f64::max);
        let es = (sigma_model - sigma_plant).amax() / scale1;
        let eo = (omega_model - omega_plant).amax() / scale2;
        assert!(es < 1e-9, "sigma rows differ by {es:e} (relative) at {x:?}");
        assert!(eo < 1e-9, "rate rows differ by {eo:e} (relative) at {x:?}");
        worst = (worst.0.max(es), worst.1.max(eo));
        // The surface columns of G2 δ carry a real share of the rate rows (the check is sharp).
        let surfaces = mf.g2.columns(0, 3) * delta.rows(0, 3);
        surface_share = surface_share.max(surfaces.amax() / scale2);
    }
    println!(
        "F-16 decomposition: worst relative residuals sigma {:.2e}, rates {:.2e}",
        worst.0, worst.1
    );
    assert!(surface_share > 0.3, "surface share {surface_share}");
}

/// MODEL.md §3.2–3.3 on the F-16: G2 equals the finite-difference Jacobian of the plant's rate
/// rows with respect to the seven actuator positions (at p = r = 0, nozzles at zero where the
/// linearised nozzle model is exact to first order, de inside a δh segment), and the drift f2
/// is what remains: `omega_dot = f2 + G2 delta` with eta = 0, theta = 0 at such states.
#[test]
fn g2_and_f2_equal_finite_differences_of_the_f16_plant() {
    let plant = Plant::new(f16());
    for (alpha_deg, beta_deg, de_deg, thrust) in [
        (7.5, 0.0, -5.3, 4500.0),
        (18.0, 4.0, -5.3, 20000.0),
        (36.0, -6.0, 7.0, 30000.0),
        (52.0, 3.0, -14.0, 45000.0),
    ] {
        let mut delta = [0.0; 7];
        delta[0] = 2.0 * DEG;
        delta[1] = de_deg * DEG;
        delta[2] = -3.0 * DEG;
        let x = PlantState {
            vt: 110.0,
            alpha: alpha_deg * DEG,
            beta: beta_deg * DEG,
            q: 0.1,
            quat: euler_to_quat(0.1, 0.2, 0.0),
            h: 5000.0,
            delta,
            ..PlantState::default()
        };
        let u = PlantInput {
            u_c: delta,
            thrust_n: thrust,
        };
        let rates = |s: &PlantState| Vector3::from(plant.evaluate(s, &u).omega_s_dot);
        let mf = regressors::evaluate(&plant.airframe, &measured(&x, &u));
        for j in 0..7 {
            let step = 1e-6;
            let (mut xp, mut xm) = (x, x);
            xp.delta[j] += step;
            xm.delta[j] -= step;
            let col = (rates(&xp) - rates(&xm)) / (2.0 * step);
            let g = mf.g2.column(j).into_owned();
            let scale = g.amax().max(col.amax());
            assert!(scale > 0.0, "column {j} is zero");
            for i in 0..3 {
                assert!(
                    (col[i] - g[i]).abs() <= 1e-6 * scale,
                    "alpha {alpha_deg}: G2[{i},{j}] = {:.9e}, finite difference {:.9e}",
                    g[i],
                    col[i]
                );
            }
        }
        let d = SVector::<f64, 7>::from_column_slice(&x.delta);
        let drift = rates(&x) - mf.g2 * d;
        for i in 0..3 {
            assert_rel(
                &format!("alpha {alpha_deg}: f2[{i}]"),
                mf.f2[i],
                drift[i],
                1e-9,
                1e-9,
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Trim.

/// MODEL.md §6 on the F-16 (§4.6): level trims converge to an exact equilibrium (all six
/// rigid-body derivatives below 1e-9, re-evaluated independently) at alpha 5, 7.5, 10, 15° at
/// 5000 m and at other altitudes, with and without the scenario (a) uncertainties; lateral
/// deflections and bank stay exactly zero in symmetric trim.
#[test]
fn f16_trims_are_exact_equilibria() {
    let af = f16();
    for (dc, what) in [
        (Uncertainty::default(), "nominal"),
        (uncertainty_a(), "scenario (a) dC"),
    ] {
        let plant = Plant::with_uncertainty(af.clone(), dc);
        for (h, alpha) in [
            (5000.0, 5.0),
            (5000.0, 7.5),
            (5000.0, 10.0),
            (5000.0, 15.0),
            (1000.0, 7.5),
            (9000.0, 7.5),
            (2000.0, 12.0),
        ] {
            let req = TrimRequest {
                altitude_m: h,
                alpha_rad: alpha * DEG,
            };
            let t =
                trim(&plant, &req).unwrap_or_else(|e| panic!("{what}, h {h}, alpha {alpha}: {e}"));
            assert!(t.max_residual() < 1e-9, "{what}: residual {:?}", t.residual);
            let d = plant.derivative(&t.state, &t.input());
            for (name, v) in [
                ("Vt_dot", d.vt),
                ("alpha_dot", d.alpha),
                ("beta_dot", d.beta),
                ("p_dot", d.p),
                ("q_dot", d.q),
                ("r_dot", d.r),
            ] {
                assert!(
                    v.abs() < 1e-9,
                    "{what}, h {h}, alpha {alpha}: {name} = {v:e}"
                );
            }
            // Level: climb rate zero.
            assert!(d.h.abs() < 1e-6, "{what}: h_dot = {}", d.h);
            for i in [0, 2, 3, 4] {
                assert_eq!(t.delta_rad[i], 0.0, "{what}: lateral deflection {i}");
            }
            assert_eq!(t.phi_rad, 0.0);
            println!(
                "{what:>16} h {h:>6} alpha {alpha:>5}: Vt {:9.4} T {:9.2} de {:8.4} dz {:8.4} ({} iterations)",
                t.vt_m_s,
                t.thrust_n,
                t.delta_rad[1] / DEG,
                t.delta_rad[5] / DEG,
                t.iterations
            );
        }
    }
}

/// The data README's check value (MODEL.md §4.6, §6): level trim of the F-16 at 5000 m and
/// alpha 7.5° needs Vt = 131.3336 m/s, T = 4532.75 N per engine, de = −5.2669°,
/// dzl = dzr = −0.3283°. And the envelope of level trim at 5000 m for alpha −5..60° in 2.5°
/// steps, printed and checked against what this model gives: trims from 2.5° (Vt 235.9 m/s) to
/// 60° (Vt 46.3 m/s, T 38.2 kN per engine), none at or below 0°.
#[test]
fn f16_trim_check_value_and_envelope_at_5000_m() {
    let plant = Plant::new(f16());
    let t = trim(&plant, &TrimRequest::default()).unwrap();
    assert_close("Vt", t.vt_m_s, 131.3336, 5e-5);
    assert_close("T", t.thrust_n, 4532.75, 5e-3);
    assert_close("de", t.delta_rad[1] / DEG, -5.2669, 5e-5);
    assert_close("dzl", t.delta_rad[5] / DEG, -0.3283, 5e-5);
    assert_close("dzr", t.delta_rad[6] / DEG, -0.3283, 5e-5);
    println!(" alpha_deg      Vt_m_s   T_N/engine     de_deg     dz_deg  qbar_Pa");
    let mut trims = Vec::new();
    let mut alpha = -5.0;
    while alpha <= 60.0 + 1e-9 {
        let req = TrimRequest {
            altitude_m: 5000.0,
            alpha_rad: alpha * DEG,
        };
        match trim(&plant, &req) {
            Ok(t) => {
                assert!(t.max_residual() < 1e-9);
                println!(
                    "{alpha:>10.1} {:>11.4} {:>12.2} {:>10.4} {:>10.4} {:>8.1}",
                    t.vt_m_s,
                    t.thrust_n,
                    t.delta_rad[1] / DEG,
                    t.delta_rad[5] / DEG,
                    t.qbar_pa
                );
                trims.push((alpha, Some(t)));
            }
            Err(e) => {
                let why = match &e {
                    TrimError::NotConverged { .. } => String::from("no level trim (Newton)"),
                    TrimError::Infeasible {
                        quantity, value, ..
                    } => {
                        format!("infeasible: {quantity} = {value:.3}")
                    }
                    other => other.to_string(),
                };
                println!("{alpha:>10.1}   {why}");
                trims.push((alpha, None));
            }
        }
        alpha += 2.5;
    }
    // The envelope as measured: no level flight at alpha ≤ 0 (no lift to carry the weight),
    // level trim at every step from 2.5° to 60°, airspeed falling with alpha, the least thrust
    // at 7.5° (near the best lift-to-drag ratio), and above the 50–55° surface blend the pitch
    // trimmed by the nozzles alone (de exactly zero).
    for (alpha, t) in &trims {
        assert_eq!(t.is_some(), *alpha > 0.0, "alpha {alpha}");
    }
    let ok: Vec<_> = trims
        .iter()
        .filter_map(|(a, t)| t.as_ref().map(|t| (*a, t)))
        .collect();
    assert_eq!(ok.len(), 24);
    for w in ok.windows(2) {
        assert!(
            w[1].1.vt_m_s < w[0].1.vt_m_s,
            "Vt at {} vs {}",
            w[1].0,
            w[0].0
        );
    }
    let least = ok
        .iter()
        .min_by(|a, b| a.1.thrust_n.total_cmp(&b.1.thrust_n))
        .unwrap();
    assert_eq!(least.0, 7.5);
    for (alpha, t) in &ok {
        assert_eq!(t.delta_rad[1] == 0.0, *alpha >= 55.0, "de at alpha {alpha}");
        assert!(t.delta_rad[1] < 0.0 || *alpha >= 55.0);
    }
}

// ---------------------------------------------------------------------------------------------
// Open loop.

/// Longitudinal state `[Vt, alpha, q, theta, h, eta_Z, eta_m]`.
const NL: usize = 7;
type ML = SMatrix<f64, NL, NL>;
type VL = SVector<f64, NL>;

/// The wings-level plant state of longitudinal state `z`; actuators and thrust at trim.
fn long_state(t: &flightbench::model::Trim, z: &VL) -> PlantState {
    PlantState {
        vt: z[0],
        alpha: z[1],
        q: z[2],
        quat: euler_to_quat(0.0, z[3], 0.0),
        h: z[4],
        eta: [0.0, z[5], 0.0, z[6], 0.0],
        ..t.state
    }
}

/// Longitudinal state of a plant state (wings level: theta from the quaternion).
fn long_of(s: &PlantState) -> VL {
    VL::from_column_slice(&[s.vt, s.alpha, s.q, s.euler()[1], s.h, s.eta[1], s.eta[3]])
}

fn long_rhs(plant: &Plant, t: &flightbench::model::Trim, z: &VL) -> VL {
    let d = plant.derivative(&long_state(t, z), &t.input());
    // Wings level, r = 0: theta_dot = q.
    VL::from_column_slice(&[d.vt, d.alpha, d.q, z[2], d.h, d.eta[1], d.eta[3]])
}

/// Central-difference Jacobian of the longitudinal dynamics at a trim.
fn long_jacobian(plant: &Plant, t: &flightbench::model::Trim) -> (VL, ML) {
    let z0 = long_of(&t.state);
    let steps = VL::from_column_slice(&[1e-3, 1e-6, 1e-6, 1e-6, 1e-1, 1e-6, 1e-6]);
    let mut a = ML::zeros();
    for j in 0..NL {
        let (mut zp, mut zm) = (z0, z0);
        zp[j] += steps[j];
        zm[j] -= steps[j];
        a.set_column(
            j,
            &((long_rhs(plant, t, &zp) - long_rhs(plant, t, &zm)) / (2.0 * steps[j])),
        );
    }
    (z0, a)
}

/// Integrate the linear model `dz/dt = A z` with RK4 at step `h` (the same scheme the plant
/// is flown with).
fn rk4_linear(a: &ML, z: &VL, h: f64) -> VL {
    let k1 = a * z;
    let k2 = a * (z + 0.5 * h * k1);
    let k3 = a * (z + 0.5 * h * k2);
    let k4 = a * (z + h * k3);
    z + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
}

/// Eigenvalues identified from a sampled trajectory (dynamic mode decomposition): the
/// least-squares one-step map `Φ` of the first five longitudinal deviations (rows scaled to
/// unit RMS), `λ = ln μ(Φ) / dt`.
fn identified_eigenvalues(samples: &[VL], dt: f64) -> Vec<Complex<f64>> {
    let n = samples.len() - 1;
    let mut rms = [0.0f64; 5];
    for s in samples {
        for i in 0..5 {
            rms[i] += s[i] * s[i] / samples.len() as f64;
        }
    }
    let scale = rms.map(|r| 1.0 / r.sqrt());
    let z0 = DMatrix::from_fn(5, n, |i, k| samples[k][i] * scale[i]);
    let z1 = DMatrix::from_fn(5, n, |i, k| samples[k + 1][i] * scale[i]);
    let gram = &z0 * z0.transpose();
    let phi = &z1 * z0.transpose() * gram.try_inverse().expect("trajectory spans the modes");
    let phi = SMatrix::<f64, 5, 5>::from_fn(|i, j| phi[(i, j)]);
    let mut ev: Vec<Complex<f64>> = phi
        .complex_eigenvalues()
        .iter()
        .map(|mu| Complex::new(mu.norm().ln(), mu.im.atan2(mu.re)) / dt)
        .collect();
    sort_modes(&mut ev);
    ev
}

/// Sort eigenvalues by real part, then imaginary part.
fn sort_modes(ev: &mut [Complex<f64>]) {
    ev.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
}

/// The nearest eigenvalue of `ev` to `l`.
fn nearest(ev: &[Complex<f64>], l: Complex<f64>) -> Complex<f64> {
    *ev.iter()
        .min_by(|a, b| (*a - l).norm().total_cmp(&(*b - l).norm()))
        .unwrap()
}

/// Fly the trimmed plant open loop (inputs held at trim) from `x0` for `duration` s, returning
/// the longitudinal deviation from trim every `every` steps, and the largest |beta|, |p|, |r|.
fn fly_open_loop(
    plant: &Plant,
    t: &flightbench::model::Trim,
    x0: &PlantState,
    duration: f64,
    every: usize,
) -> (Vec<(f64, VL)>, f64) {
    let input = t.input();
    let sys = OpenLoop {
        plant: plant.clone(),
        input: move |_t| input,
    };
    let z_trim = long_of(&t.state);
    let mut x = x0.to_array();
    let mut out = Vec::new();
    let mut lateral = 0.0f64;
    let r = simulate(
        &sys,
        &mut x,
        0.005,
        steps_for(duration, 0.005),
        None,
        |k, time, x, _| {
            let s = PlantState::from_slice(x);
            lateral = lateral.max(s.beta.abs()).max(s.p.abs()).max(s.r.abs());
            if k % every == 0 {
                out.push((time, long_of(&s) - z_trim));
            }
        },
    );
    assert!(r.divergence.is_none());
    (out, lateral)
}

/// MODEL.md §4.6, §6, §7 on the F-16 at 5000 m, alpha 7.5° (CG 0.30 c̄, 0.05 c̄ ahead of the
/// data's reference): the trim is held exactly for 10 s open loop; the finite-difference
/// Jacobian of the longitudinal plant at trim has a stable short period and a lightly damped
/// phugoid (measured: −0.7016 ± 1.0183i and −0.0042 ± 0.0922i s⁻¹); the 10 s nonlinear response
/// to a 0.2° alpha disturbance follows the linearisation (alpha to 0.1 % of its excursion,
/// airspeed to 1 %), and the short-period eigenvalues identified from that flight (DMD) equal the
/// Jacobian's to 0.2 %: the aircraft stays near trim, with the short period damped out.
#[test]
fn f16_open_loop_at_7_5_deg_is_stable_and_follows_its_linearisation() {
    let plant = Plant::new(f16());
    let t = trim(&plant, &TrimRequest::default()).unwrap();
    // Undisturbed: the equilibrium holds (the residual is below 1e-9).
    let (track, lateral) = fly_open_loop(&plant, &t, &t.state, 10.0, 1);
    let worst = track.iter().fold(0.0f64, |m, (_, d)| {
        m.max(d[1].abs() / DEG)
            .max(d[0].abs())
            .max(d[2].abs() / DEG)
    });
    println!("7.5 deg trim held open loop: largest deviation {worst:.2e} (deg, m/s, deg/s)");
    assert!(worst < 1e-6, "trim drifted by {worst:e}");
    assert_eq!(lateral, 0.0);

    let (_, a) = long_jacobian(&plant, &t);
    let mut ev: Vec<Complex<f64>> = a.complex_eigenvalues().iter().copied().collect();
    sort_modes(&mut ev);
    println!("Jacobian eigenvalues at 7.5 deg: {ev:.5?}");
    let sp = nearest(&ev, Complex::new(-0.70, 1.02));
    let ph = nearest(&ev, Complex::new(-0.004, 0.092));
    println!(
        "short period {:.4} ± {:.4}i (wn {:.4} rad/s, zeta {:.4}); phugoid {:.5} ± {:.5}i (period {:.1} s, zeta {:.4})",
        sp.re,
        sp.im,
        sp.norm(),
        -sp.re / sp.norm(),
        ph.re,
        ph.im,
        2.0 * std::f64::consts::PI / ph.im,
        -ph.re / ph.norm()
    );
    assert_close("short-period real part", sp.re, -0.7016, 2e-3);
    assert_close("short-period frequency", sp.im, 1.0183, 2e-3);
    assert_close("phugoid real part", ph.re, -0.00415, 2e-4);
    assert_close("phugoid frequency", ph.im, 0.0922, 5e-4);
    assert!(ev.iter().all(|l| l.re < 1e-6), "an unstable mode: {ev:?}");

    // Disturbed by 0.2° of alpha: nonlinear flight against the linear model.
    let mut x0 = t.state;
    x0.alpha += 0.2 * DEG;
    let (track, _) = fly_open_loop(&plant, &t, &x0, 10.0, 1);
    let mut zl = VL::zeros();
    zl[1] = 0.2 * DEG;
    let (mut worst, mut excursion) = (0.0f64, 0.0f64);
    let (mut worst_v, mut excursion_v) = (0.0f64, 0.0f64);
    for (_, d) in &track {
        worst = worst.max((d[1] - zl[1]).abs());
        excursion = excursion.max(zl[1].abs());
        worst_v = worst_v.max((d[0] - zl[0]).abs());
        excursion_v = excursion_v.max(zl[0].abs());
        zl = rk4_linear(&a, &zl, 0.005);
    }
    let (_, end) = track.last().unwrap();
    println!(
        "0.2 deg alpha disturbance: nonlinear - linear alpha at most {:.2e} deg ({:.3} % of {:.3} deg); \
         at 10 s dalpha {:+.4} deg, dVt {:+.4} m/s",
        worst / DEG,
        100.0 * worst / excursion,
        excursion / DEG,
        end[1] / DEG,
        end[0]
    );
    println!(
        "  airspeed (phugoid): nonlinear - linear at most {worst_v:.2e} m/s of {excursion_v:.3} m/s"
    );
    assert!(
        worst < 1e-3 * excursion,
        "nonlinear alpha left the linearisation"
    );
    assert!(
        worst_v < 1e-2 * excursion_v,
        "nonlinear Vt left the linearisation"
    );
    // Near trim after 10 s: the short period is gone, the phugoid has barely started.
    assert!(
        end[1].abs() < 0.05 * 0.2 * DEG,
        "alpha at 10 s {:e}",
        end[1]
    );
    assert!(end[0].abs() < 0.5, "Vt at 10 s {}", end[0]);
    // The modes the flight itself shows (every 0.05 s). Ten seconds identify the short period
    // sharply; the 68 s phugoid only roughly (it is checked through the airspeed above).
    let samples: Vec<VL> = track.iter().step_by(10).map(|(_, d)| *d).collect();
    let seen = identified_eigenvalues(&samples, 0.05);
    println!("eigenvalues identified from the 10 s flight: {seen:.5?}");
    for want in [sp, sp.conj()] {
        let got = nearest(&seen, want);
        assert!(
            (got - want).norm() < 2e-3 * want.norm(),
            "flight shows {got:.5}, Jacobian {want:.5}"
        );
    }
}

/// Where the F-16 is unstable (MODEL.md §4.6 tables; 5000 m, alpha 12.5°, between the 10° and
/// 15° breakpoints, where trim elevator rises with alpha: static instability), the Jacobian has a
/// real positive root (measured +0.3258 s⁻¹, doubling in 2.1 s). Flown open loop from a 0.01°
/// disturbance along that mode's eigenvector, the nonlinear aircraft diverges at the same rate
/// (to 2 %) for 10 s, nose up for a nose-up start.
#[test]
fn f16_open_loop_at_12_5_deg_diverges_at_the_unstable_eigenvalue() {
    let plant = Plant::new(f16());
    let t = trim(
        &plant,
        &TrimRequest {
            altitude_m: 5000.0,
            alpha_rad: 12.5 * DEG,
        },
    )
    .unwrap();
    let (_, a) = long_jacobian(&plant, &t);
    let mut ev: Vec<Complex<f64>> = a.complex_eigenvalues().iter().copied().collect();
    sort_modes(&mut ev);
    println!("Jacobian eigenvalues at 12.5 deg: {ev:.5?}");
    let lambda = ev.last().unwrap();
    assert!(lambda.im == 0.0, "{lambda}");
    let lambda = lambda.re;
    assert_close("unstable root", lambda, 0.3258, 2e-3);
    // Its eigenvector: the null vector of A − λ I.
    let svd = (a - ML::identity() * lambda).svd(false, true);
    let k = svd.singular_values.imin();
    let mut v = svd.v_t.unwrap().row(k).transpose();
    v /= v[1];
    v *= 0.01 * DEG;
    let mut x0 = long_state(&t, &(long_of(&t.state) + v));
    x0.quat = euler_to_quat(0.0, t.theta_rad + v[3], 0.0);
    let (track, lateral) = fly_open_loop(&plant, &t, &x0, 10.0, 20);
    assert_eq!(lateral, 0.0);
    // ln|dalpha| against t: least-squares slope.
    assert!(
        track.iter().all(|(_, d)| d[1] > 0.0),
        "the divergence is nose up"
    );
    let pts: Vec<(f64, f64)> = track.iter().map(|(t, d)| (*t, d[1].ln())).collect();
    let n = pts.len() as f64;
    let (st, sy) = pts.iter().fold((0.0, 0.0), |(a, b), (t, y)| (a + t, b + y));
    let (mt, my) = (st / n, sy / n);
    let (num, den) = pts.iter().fold((0.0, 0.0), |(a, b), (t, y)| {
        (a + (t - mt) * (y - my), b + (t - mt) * (t - mt))
    });
    let rate = num / den;
    let (_, end) = track.last().unwrap();
    let overall = (end[1] / (0.01 * DEG)).ln() / 10.0;
    println!(
        "12.5 deg: unstable root {lambda:.4} 1/s; observed divergence rate {rate:.4} 1/s (fit), \
         {overall:.4} 1/s (end to end); dalpha 0.01 -> {:.4} deg in 10 s",
        end[1] / DEG
    );
    assert_rel("observed divergence rate", rate, lambda, 0.02, 0.0);
    assert_rel("end-to-end divergence rate", overall, lambda, 0.02, 0.0);
    // It stayed between the alpha breakpoints, where the linearisation holds.
    assert!(end[1] / DEG < 2.5);
}

/// The longitudinal modes of the F-16 across the level-trim envelope at 5000 m (MODEL.md §4.6,
/// §6), from the Jacobian at trims between alpha breakpoints: stable at 2.5°, 7.5° and 57.5°;
/// elsewhere a real divergence (12.5°, 27.5°, 47.5°, 52.5°) or an unstable phugoid. Printed as a
/// table; the stability of each trim is asserted as measured.
#[test]
fn f16_longitudinal_modes_across_the_trim_envelope() {
    let plant = Plant::new(f16());
    println!(
        " alpha_deg  max_re_1/s  eigenvalues (1/s; the altitude mode ~0 and eta lags omitted)"
    );
    let stable = [2.5, 7.5, 57.5];
    let real_divergence = [12.5, 27.5, 47.5, 52.5];
    for k in 0..12 {
        let alpha = 2.5 + 5.0 * k as f64;
        let t = trim(
            &plant,
            &TrimRequest {
                altitude_m: 5000.0,
                alpha_rad: alpha * DEG,
            },
        )
        .unwrap_or_else(|e| panic!("alpha {alpha}: {e}"));
        let (_, a) = long_jacobian(&plant, &t);
        let mut ev: Vec<Complex<f64>> = a
            .complex_eigenvalues()
            .iter()
            .copied()
            .filter(|l| l.norm() > 1e-3 && l.re > -3.0)
            .collect();
        sort_modes(&mut ev);
        let worst = ev.last().unwrap();
        let text: Vec<String> = ev
            .iter()
            .map(|l| format!("{:+.4}{:+.4}i", l.re, l.im))
            .collect();
        println!("{alpha:>10.1} {:>+11.4}  {}", worst.re, text.join("  "));
        if stable.contains(&alpha) {
            assert!(worst.re < -1e-3, "alpha {alpha}: {ev:?}");
        } else {
            assert!(worst.re > 1e-3, "alpha {alpha}: {ev:?}");
            assert_eq!(
                worst.im == 0.0,
                real_divergence.contains(&alpha),
                "alpha {alpha}: {worst}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Symmetry.

/// MODEL.md §2, §4.6: the TP-1538 tables are symmetric at β = 0 (Cy, Cl, Cn of every δh layer
/// vanish there) and the increments are multiplied by da = dr = 0, so symmetric flight with
/// symmetric inputs — a ±6° elevator doublet (crossing the δh breakpoint 0), a symmetric
/// pitch-nozzle pulse, a thrust increase — keeps beta, p, r, phi, da, dr, the yaw nozzles and
/// the lateral unsteady states exactly zero (== 0.0) for 10 s open loop, while the longitudinal
/// motion is large.
#[test]
fn f16_symmetric_open_loop_flight_stays_exactly_symmetric() {
    let plant = Plant::new(f16());
    let t = trim(&plant, &TrimRequest::default()).unwrap();
    let base = t.input();
    let sys = OpenLoop {
        plant,
        input: move |time: f64| {
            let mut u = base;
            if (1.0..2.0).contains(&time) {
                u.u_c[1] += 6.0 * DEG;
            } else if (2.0..3.0).contains(&time) {
                u.u_c[1] -= 6.0 * DEG;
            }
            if (4.0..5.0).contains(&time) {
                u.u_c[5] -= 3.0 * DEG;
                u.u_c[6] -= 3.0 * DEG;
            }
            u.thrust_n *= 1.0 + 0.5 * (time / 10.0);
            u
        },
    };
    let mut x = t.state.to_array();
    let (mut alpha_span, mut de_span) = ((f64::MAX, f64::MIN), (f64::MAX, f64::MIN));
    let out = simulate(
        &sys,
        &mut x,
        0.005,
        steps_for(10.0, 0.005),
        None,
        |_, _, x, ev| {
            let s = PlantState::from_slice(x);
            for (name, v) in [
                ("beta", s.beta),
                ("p", s.p),
                ("r", s.r),
                ("phi", s.euler()[0]),
                ("da", s.delta[0]),
                ("dr", s.delta[2]),
                ("dyl", s.delta[3]),
                ("dyr", s.delta[4]),
                ("eta_Y", s.eta[0]),
                ("eta_l", s.eta[2]),
                ("eta_n", s.eta[4]),
                ("CY", ev.coeffs[1]),
                ("Cl", ev.coeffs[3]),
                ("Cn", ev.coeffs[5]),
            ] {
                assert_eq!(v, 0.0, "{name}");
            }
            alpha_span = (alpha_span.0.min(s.alpha), alpha_span.1.max(s.alpha));
            de_span = (de_span.0.min(s.delta[1]), de_span.1.max(s.delta[1]));
        },
    );
    assert!(out.divergence.is_none());
    let span = (alpha_span.1 - alpha_span.0) / DEG;
    println!(
        "symmetric doublet: alpha {:.3}..{:.3} deg, de {:.3}..{:.3} deg",
        alpha_span.0 / DEG,
        alpha_span.1 / DEG,
        de_span.0 / DEG,
        de_span.1 / DEG
    );
    // The doublet crossed the δh breakpoint 0 and moved alpha by degrees.
    assert!(
        de_span.1 > 0.0 && de_span.0 / DEG < -10.0,
        "de span {de_span:?}"
    );
    assert!(span > 2.0, "alpha span {span} deg");
}

/// MODEL.md §8.1 scenario (a) (`aoa-ncea`, alpha 7.5 → 20 → 0 → 12 → 7.5°, beta_d = ps_d = 0,
/// dCZ = −0.2, dCm = +0.06) flown closed loop on the F-16 tables (§4.6): symmetric commands and
/// a symmetric aircraft keep beta, p, r, da, dr, the yaw nozzles, the lateral unsteady states and
/// their estimates, and the lateral surface demands exactly zero for the whole run.
#[test]
fn f16_closed_loop_aoa_ncea_stays_exactly_symmetric() {
    let sc = Scenario::load("aoa-ncea", &["airframe=\"f16-tp1538\"".into()]).unwrap();
    assert!(sc.airframe.aero_digest().is_some(), "{}", sc.airframe.name);
    let built = sc.build().unwrap();
    let mut n = 0usize;
    let mut alpha_span = (f64::MAX, f64::MIN);
    let mut check = |f: &Frame| {
        let s = &f.plant_state;
        for (name, v) in [
            ("beta", s.beta),
            ("p", s.p),
            ("r", s.r),
            ("da", s.delta[0]),
            ("dr", s.delta[2]),
            ("dyl", s.delta[3]),
            ("dyr", s.delta[4]),
            ("eta_Y", s.eta[0]),
            ("eta_l", s.eta[2]),
            ("eta_n", s.eta[4]),
            ("eta_hat_Y", f.control.eta_hat[0]),
            ("eta_hat_l", f.control.eta_hat[2]),
            ("eta_hat_n", f.control.eta_hat[4]),
            ("u_d da", f.control.u_d[0]),
            ("u_d dr", f.control.u_d[2]),
        ] {
            assert_eq!(v, 0.0, "{name} at t = {}", f.t_s);
        }
        alpha_span = (alpha_span.0.min(s.alpha), alpha_span.1.max(s.alpha));
        n += 1;
    };
    use flightbench::sim::runner;
    let r = runner::run(
        &sc,
        &runner::RunOptions::default().built(&built),
        &mut [&mut check],
    )
    .unwrap();
    println!(
        "aoa-ncea on the F-16: {} ({} frames, alpha {:.2}..{:.2} deg, rmse {:.4} deg)",
        r.status,
        n,
        alpha_span.0 / DEG,
        alpha_span.1 / DEG,
        r.metrics.rmse_deg
    );
    assert!(r.is_ok(), "{}", r.status);
    assert_eq!(n, built.n_steps + 1);
    // The run really manoeuvred (the 20° hold and the push-over to 0°).
    assert!(
        alpha_span.1 / DEG > 19.0 && alpha_span.0 / DEG < 1.0,
        "{alpha_span:?}"
    );
}

/// The closed loop passes the controller the plant's values of functions of the (noise-free)
/// measurements — trigonometry, atmosphere and, when the plant flies the controller's very
/// model, the aerodynamic build-up (MODEL.md §4.6). This must be a saved evaluation, never a
/// different number: along a flown trajectory, on both airframes, the controller's signals and
/// state derivative with the shared values equal those it computes itself, bit for bit.
#[test]
fn shared_evaluations_change_no_bit_of_the_controller() {
    use flightbench::control::controller::Measurements;
    use flightbench::control::layout::N_CTRL;
    use flightbench::model::plant::N_PLANT;
    use flightbench::sim::rk4_step;
    use flightbench::sim::scenario::Scenario;
    for name in ["herbst-case1", "f16-herbst-case1"] {
        let built = Scenario::load(name, &[]).unwrap().build().unwrap();
        let cl = &built.closed_loop;
        assert!(cl.plant.airframe.aero.same_as(&cl.controller.airframe.aero));
        let mut x = built.x0;
        let h = built.step_s;
        let mut checked = 0;
        for k in 0..2400 {
            let t = k as f64 * h;
            if k % 200 == 0 {
                let (shared, commands) = cl.controller_inputs(t, &x);
                let shared_aero = shared.shared.and_then(|s| s.aero);
                assert!(
                    shared_aero.is_some(),
                    "{name}: the aerodynamics are not shared"
                );
                let own = Measurements {
                    shared: None,
                    ..shared
                };
                let xc = &x[N_PLANT..];
                let (mut d1, mut d2) = ([0.0; N_CTRL], [0.0; N_CTRL]);
                let a = cl.controller.evaluate(&own, &commands, xc, Some(&mut d1));
                let b = cl
                    .controller
                    .evaluate(&shared, &commands, xc, Some(&mut d2));
                assert_eq!(a, b, "{name} at t = {t}");
                assert_eq!(d1, d2, "{name} at t = {t}");
                checked += 1;
            }
            rk4_step(cl, t, &mut x, h);
        }
        assert_eq!(checked, 12);
    }
}
