//! The controller's model functions (MODEL.md §5.1): f1, f2, W1, W2, D1, D2, G2 and the partial
//! derivatives of D, computed from measured signals only.
//!
//! They are the paper's model (5): `sigma_dot = f1 + W1 eta + G1 omega_bar + D1 theta1` and
//! `omega_dot = f2 + W2 eta + G2 delta + D2 theta2`, with sigma = [alpha, beta],
//! omega = [ps, qs, rs], omega_bar = [qs, rs]. The nominal model has no eta and no dC; those
//! enter only through the regressors W and D.

use crate::model::aero::{self, ControlDerivatives, NominalCoefficients};
use crate::model::aerodynamics::AeroEval;
use crate::model::airframe::{Airframe, N_ACT};
use crate::model::atmosphere::{self, G0};
use crate::model::effectiveness::{self, G2Matrix};
use crate::model::plant::PlantState;
use crate::model::propulsion;
use crate::model::unsteady::N_ETA;
use nalgebra::{Matrix2x3, Matrix3, SMatrix, Vector2, Vector3};

/// 2×5 regressor of eta in the sigma rows.
pub type W1Matrix = SMatrix<f64, 2, N_ETA>;
/// 3×5 regressor of eta in the rate rows.
pub type W2Matrix = SMatrix<f64, 3, N_ETA>;

/// Signals the controller measures (MODEL.md §5: alpha, beta, p, q, r, Vt, h, attitude for
/// gravity, T, actuator positions delta).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measured {
    pub vt: f64,
    pub alpha: f64,
    pub beta: f64,
    pub p: f64,
    pub q: f64,
    pub r: f64,
    /// Attitude quaternion (used only for the gravity direction cosines).
    pub quat: [f64; 4],
    pub h: f64,
    /// Thrust per engine \[N\].
    pub thrust_n: f64,
    /// Measured actuator positions \[rad\].
    pub delta: [f64; N_ACT],
}

impl Measured {
    /// The measurements of a plant state in this noise-free simulation (MODEL.md §5, §5.9): the
    /// state itself, with the thrust per engine `thrust_n`.
    pub fn of_plant(x: &PlantState, thrust_n: f64) -> Self {
        Self {
            vt: x.vt,
            alpha: x.alpha,
            beta: x.beta,
            p: x.p,
            q: x.q,
            r: x.r,
            quat: x.quat,
            h: x.h,
            thrust_n,
            delta: x.delta,
        }
    }
}

/// The model functions at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelFunctions {
    /// Air density and its altitude gradient at the measured altitude (§2.1).
    pub rho: f64,
    pub drho_dh: f64,
    pub qbar: f64,
    /// `QS = Qbar S`.
    pub qs_n: f64,
    /// `k = QS/(m Vt)`.
    pub k: f64,
    /// `f_alpha` of §5.1 (first entry of f1).
    pub f_alpha: f64,
    pub f1: Vector2<f64>,
    pub f2: Vector3<f64>,
    pub w1: W1Matrix,
    pub w2: W2Matrix,
    pub d1: Matrix2x3<f64>,
    pub d2: Matrix3<f64>,
    pub g2: G2Matrix,
    pub dd1_dalpha: Matrix2x3<f64>,
    pub dd1_dbeta: Matrix2x3<f64>,
    pub dd2_dalpha: Matrix3<f64>,
    /// Stability-axis rates `[ps, qs, rs]`.
    pub omega: Vector3<f64>,
    pub nominal: NominalCoefficients,
    pub control: ControlDerivatives,
}

/// Map body moments `[L, M, N]` to stability-axis angular accelerations through §2.6:
/// `[(c3 c_a + c4 s_a) L + (c4 c_a + c9 s_a) N, c7 M, (−c3 s_a + c4 c_a) L + (−c4 s_a + c9 c_a) N]`.
pub fn moment_to_rate(af: &Airframe, alpha: f64, moment: &Vector3<f64>) -> Vector3<f64> {
    let c = &af.inertia;
    let (sa, ca) = alpha.sin_cos();
    Vector3::new(
        (c.c3 * ca + c.c4 * sa) * moment.x + (c.c4 * ca + c.c9 * sa) * moment.z,
        c.c7 * moment.y,
        (-c.c3 * sa + c.c4 * ca) * moment.x + (-c.c4 * sa + c.c9 * ca) * moment.z,
    )
}

/// Evaluate f1, f2, W1, W2, D1, D2, G2 and dD/dalpha, dD/dbeta (MODEL.md §5.1, §3.2–3.3).
#[inline]
pub fn evaluate(af: &Airframe, m: &Measured) -> ModelFunctions {
    evaluate_with(af, m, None)
}

/// Pure functions of the measured signals that the closed loop has already computed at exactly
/// these values (the plant evaluates them at its state, which a noise-free measurement equals):
/// passing them on saves the work and changes no bit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shared {
    /// `Trig::new(alpha, beta)`.
    pub trig: aero::Trig,
    /// `atmosphere::air(h)`.
    pub air: atmosphere::Air,
    /// The airframe's aerodynamic model at `(alpha, beta, Vt, p, q, r, [da, de, dr])` (MODEL.md
    /// §4.6), when the plant flies the controller's very model.
    pub aero: Option<AeroEval>,
}

/// [`evaluate`] with the quantities of [`Shared`] already computed at `m`, if available.
#[inline]
pub(crate) fn evaluate_with(
    af: &Airframe,
    m: &Measured,
    shared: Option<&Shared>,
) -> ModelFunctions {
    let c = &af.inertia;
    let mass = af.mass_kg;
    let vt = m.vt;
    let tr = match shared {
        Some(s) => s.trig,
        None => aero::Trig::new(m.alpha, m.beta),
    };
    let (sa, ca, sb, cb) = (tr.sa, tr.ca, tr.sb, tr.cb);
    let tb = sb / cb;
    let [da, de, dr, dyl, dyr, dzl, dzr] = m.delta;
    let (p, q, r) = (m.p, m.q, m.r);
    let ps = p * ca + r * sa;
    let rs = -p * sa + r * ca;

    let air = match shared {
        Some(s) => s.air,
        None => atmosphere::air(m.h),
    };
    let qbar = 0.5 * air.density_kg_m3 * vt * vt;
    let qs_n = qbar * af.s;
    let k = qs_n / (mass * vt);

    // The nominal aircraft's aerodynamics at the measured state and deflections, through the
    // seam (§4.6): `total` for the known force, `bar` for f2, `control` for G2.
    let ae = match shared.and_then(|s| s.aero.as_ref()) {
        Some(a) => *a,
        None => af.aerodynamics(&tr, vt, p, q, r, [da, de, dr]),
    };
    let (nominal, cd) = (ae.bar, ae.control);

    // Known body force Fk (§5.1): nominal aerodynamics with measured surface deflections,
    // exact nozzle force, gravity.
    let [q0, q1, q2, q3] = m.quat;
    let thrust = propulsion::exact(af, m.thrust_n, dyl, dyr, dzl, dzr);
    let fk = Vector3::new(qs_n * ae.total[0], qs_n * ae.total[1], qs_n * ae.total[2])
        + thrust.force
        + mass
            * G0
            * Vector3::new(
                2.0 * (q1 * q3 - q0 * q2),
                2.0 * (q2 * q3 + q0 * q1),
                q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3,
            );
    let f_alpha = -ps * tb + (-fk.x * sa + fk.z * ca) / (mass * vt * cb);
    let f_beta = (-fk.x * ca * sb + fk.y * cb - fk.z * sa * sb) / (mass * vt);
    let f1 = Vector2::new(f_alpha, f_beta);

    // Rate-row coefficients (§2.6).
    let roll_l = c.c3 * ca + c.c4 * sa;
    let roll_n = c.c4 * ca + c.c9 * sa;
    let yaw_l = -c.c3 * sa + c.c4 * ca;
    let yaw_n = -c.c4 * sa + c.c9 * ca;
    let qsb = qs_n * af.b;
    let f2 = Vector3::new(
        rs * (f_alpha + q)
            + (c.c1 * r + c.c2 * p) * q * ca
            + (c.c8 * p - c.c2 * r) * q * sa
            + qsb * (nominal.cl * roll_l + nominal.cn * roll_n),
        c.c5 * p * r - c.c6 * (p * p - r * r) + c.c7 * qs_n * af.cbar * nominal.cm,
        -ps * (f_alpha + q) - (c.c1 * r + c.c2 * p) * q * sa
            + (c.c8 * p - c.c2 * r) * q * ca
            + qsb * (nominal.cl * yaw_l + nominal.cn * yaw_n),
    );

    let w1 = W1Matrix::from_row_slice(&[
        0.0,
        k * ca / cb,
        0.0,
        0.0,
        0.0, //
        k * cb,
        -k * sa * sb,
        0.0,
        0.0,
        0.0,
    ]);
    let kz = k * ca / cb; // = QS c_a / (m Vt c_b)
    let w2 = W2Matrix::from_row_slice(&[
        0.0,
        rs * kz,
        qsb * roll_l,
        0.0,
        qsb * roll_n, //
        0.0,
        0.0,
        0.0,
        c.c7 * qs_n * af.cbar,
        0.0, //
        0.0,
        -ps * kz,
        qsb * yaw_l,
        0.0,
        qsb * yaw_n,
    ]);
    let d1 = Matrix2x3::new(
        -k * sa / cb,
        0.0,
        k * ca / cb, //
        -k * ca * sb,
        k * cb,
        -k * sa * sb,
    );
    let d2 = Matrix3::new(
        qsb * roll_l,
        0.0,
        qsb * roll_n, //
        0.0,
        c.c7 * qs_n * af.cbar,
        0.0, //
        qsb * yaw_l,
        0.0,
        qsb * yaw_n,
    );
    let g2 = effectiveness::g2_trig(af, sa, ca, qs_n, m.thrust_n, &cd);
    let dd1_dalpha = Matrix2x3::new(
        -k * ca / cb,
        0.0,
        -k * sa / cb, //
        k * sa * sb,
        0.0,
        -k * ca * sb,
    );
    let dd1_dbeta = Matrix2x3::new(
        -k * sa * sb / (cb * cb),
        0.0,
        k * ca * sb / (cb * cb), //
        -k * ca * cb,
        -k * sb,
        -k * sa * cb,
    );
    let dd2_dalpha = Matrix3::new(
        qsb * (-c.c3 * sa + c.c4 * ca),
        0.0,
        qsb * (-c.c4 * sa + c.c9 * ca), //
        0.0,
        0.0,
        0.0, //
        qsb * (-c.c3 * ca - c.c4 * sa),
        0.0,
        qsb * (-c.c4 * ca - c.c9 * sa),
    );
    ModelFunctions {
        rho: air.density_kg_m3,
        drho_dh: air.density_gradient_kg_m4,
        qbar,
        qs_n,
        k,
        f_alpha,
        f1,
        f2,
        w1,
        w2,
        d1,
        d2,
        g2,
        dd1_dalpha,
        dd1_dbeta,
        dd2_dalpha,
        omega: Vector3::new(ps, q, rs),
        nominal,
        control: cd,
    }
}
