//! The complete control scheme of MODEL.md §5 as one continuous-time system: state filter (7),
//! regressor filter (14), I&I observer (9), (12), (15) or the CEA observer (54), reference models
//! and command filters (§5.5), virtual control (26), control law (28) with the weighted
//! pseudo-inverse, the limited command filter (29), auxiliary filters (23), (30), compensated
//! errors (24), and the I&I estimators (34)–(41) or the CEA estimators (54).
//!
//! [`Controller::evaluate`] is a pure function of the controller state, the measurements and the
//! raw commands: it returns the state derivative and every algebraic signal. It reads only what
//! §5 lists as measured ([`Measurements`]); the plant's true eta and theta never reach it.

use super::config::{ControllerConfig, Scheme};
use super::filters::{LimitedCommandFilter, SecondOrderFilter};
use super::layout::*;
use super::regressors::{self, Measured, ModelFunctions, Shared};
use crate::model::airframe::{Airframe, N_ACT};
use crate::model::effectiveness::{self, ActVector};
use crate::model::unsteady::{self, UnsteadyVariation, N_ETA};
use crate::registry::Slot;
use nalgebra::{Matrix2x3, Matrix3, SVector, Vector2, Vector3};

type V5 = SVector<f64, N_ETA>;

/// What the controller measures (MODEL.md §5, §5.9).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurements {
    pub signals: Measured,
    /// alpha_dot, beta_dot, Vt_dot, h_dot from air data and accelerometers (§5.9).
    pub alpha_dot: f64,
    pub beta_dot: f64,
    pub vt_dot: f64,
    pub h_dot: f64,
    /// Functions of these measurements the closed loop has already computed (trigonometry of
    /// alpha and beta, the atmosphere at h, and — when the plant flies the very aerodynamic
    /// model the controller assumes, no `[aero]` or CG variation — that model, MODEL.md §4.6):
    /// in this noise-free simulation the measured state is the plant's, so the plant's values
    /// *are* the controller's; sharing them saves the work and changes no bit. `None`: the
    /// controller computes them.
    pub shared: Option<Shared>,
}

/// Raw commands of the scenario (MODEL.md §8) [rad, rad/s].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Commands {
    pub alpha_d: f64,
    pub beta_d: f64,
    pub ps_d: f64,
}

/// Every algebraic signal of the controller at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerSignals {
    pub model: ModelFunctions,
    /// State-filter errors z1 = sigma_hat − sigma, z2 = omega_hat − omega (§5.2).
    pub z1: Vector2<f64>,
    pub z2: Vector3<f64>,
    /// The observer's estimate (9),(12) (NCEA) or state (54) (CEA).
    pub eta_hat: V5,
    /// The estimate the control laws use (zero in Herbst case 3).
    pub eta_hat_used: V5,
    /// Parameter estimates as used (zero in Herbst cases 2 and 3).
    pub theta1_hat: Vector3<f64>,
    pub theta2_hat: Vector3<f64>,
    /// Filtered regressor derivatives Wbar1_dot, Wbar2_dot (14).
    pub wbar1_dot: SVector<f64, 10>,
    pub wbar2_dot: SVector<f64, 15>,
    /// Reference signals sigma_r, sigma_r_dot, ps_r, ps_r_dot (§5.5).
    pub sigma_r: Vector2<f64>,
    pub sigma_r_dot: Vector2<f64>,
    pub ps_r: f64,
    pub ps_r_dot: f64,
    /// Virtual control (26) and its filtered version.
    pub omega_bar_d: Vector2<f64>,
    pub omega_bar_r: Vector2<f64>,
    pub omega_bar_r_dot: Vector2<f64>,
    /// Tracking errors (2), (3) and compensated errors (24).
    pub e1: Vector2<f64>,
    pub e2: Vector3<f64>,
    pub xi1: Vector2<f64>,
    pub xi2: Vector3<f64>,
    pub eps1: Vector2<f64>,
    pub eps2: Vector3<f64>,
    /// Pseudo-control v of (28).
    pub v: Vector3<f64>,
    /// Surface weight w_s(alpha) of the allocation (§5.6).
    pub w_s: f64,
    /// Nominal control u_d (28) and command-filter output u_c (29).
    pub u_d: [f64; N_ACT],
    pub u_c: [f64; N_ACT],
    pub u_c_dot: [f64; N_ACT],
}

/// G1 = diag(1, −1) (§5): `G1 w = [w0, −w1]`; G1⁻¹ = G1.
#[inline]
fn g1(w: &Vector2<f64>) -> Vector2<f64> {
    Vector2::new(w[0], -w[1])
}

/// G1bar = [[0, 1, 0], [0, 0, −1]] (§5): `G1bar x = [x1, −x2]` for x ∈ R³.
#[inline]
fn g1bar(x: &Vector3<f64>) -> Vector2<f64> {
    Vector2::new(x[1], -x[2])
}

/// G1barᵀ y = [0, y0, −y1].
#[inline]
fn g1bar_t(y: &Vector2<f64>) -> Vector3<f64> {
    Vector3::new(0.0, y[0], -y[1])
}

/// The controller: configuration plus the airframe constants of its nominal model.
#[derive(Debug, Clone)]
pub struct Controller {
    pub config: ControllerConfig,
    pub airframe: Airframe,
    /// The unsteady model (a_i, b) the observer assumes; the paper treats h and B as known.
    pub unsteady_model: UnsteadyVariation,
    command_filter: LimitedCommandFilter,
}

impl Controller {
    pub fn new(config: ControllerConfig, airframe: Airframe) -> Self {
        let mut command_filter = LimitedCommandFilter::from_airframe(&airframe);
        command_filter.dynamics = config.command_filter;
        Self {
            config,
            airframe,
            unsteady_model: UnsteadyVariation::default(),
            command_filter,
        }
    }

    fn uses_ii_observer(&self) -> bool {
        self.config.scheme == Scheme::Ncea
    }

    /// Initial controller state (MODEL.md §5.2–5.7, A11), in the order of §5.7:
    /// filters at rest at the measured state, references at rest at the initial value,
    /// theta_hat(0) = 0 → omega_bar_d(0) → omega_bar_r(0) := omega_bar_d(0) → eps2(0) → phi2(0)
    /// = −Gamma2 D2ᵀ eps2(0) so that theta2_hat(0) = 0 exactly.
    pub fn initial_state(&self, meas: &Measurements, cmd: &Commands) -> [f64; N_CTRL] {
        let _ = cmd;
        let mut xc = [0.0; N_CTRL];
        let m = &meas.signals;
        let mf = regressors::evaluate_with(&self.airframe, m, meas.shared.as_ref());
        {
            let mut x = StateViewMut::new(&mut xc);
            x.set(Slot::SigmaHat, &[m.alpha, m.beta]);
            x.set(Slot::OmegaHat, mf.omega.as_slice());
            for (i, w) in x.slot(Slot::Wbar1).iter_mut().enumerate() {
                *w = mf.w1[(i / 5, i % 5)];
            }
            for (i, w) in x.slot(Slot::Wbar2).iter_mut().enumerate() {
                *w = mf.w2[(i / 5, i % 5)];
            }
            x.set(Slot::Uc, &m.delta);
            // Reference models at rest: alpha_r(0) = alpha(0), beta_r(0) = 0, ps_r(0) = 0.
            x.slot(Slot::SigmaR)[0] = m.alpha;
        }
        let cfg = &self.config;
        let (th1, th2) = if cfg.compensate_parameters {
            (
                Vector3::from(cfg.theta1_hat0),
                Vector3::from(cfg.theta2_hat0),
            )
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        // theta1_hat(0): the CEA holds it as a state; the NCEA's phi1(0) = theta1_hat(0) −
        // gamma1 D1ᵀ eps1(0), with eps1(0) = 0 (sigma_r(0) = sigma(0), xi1(0) = 0).
        StateViewMut::new(&mut xc).set(Slot::Phi1, th1.as_slice());
        if !self.uses_ii_observer() {
            StateViewMut::new(&mut xc).set(Slot::Phi2, th2.as_slice());
        }
        // omega_bar_d(0) from theta1_hat(0) with eta_hat = 0 and e1 = 0; the virtual-control
        // filter starts at its input (A11).
        let sig = self.evaluate(meas, cmd, &xc, None);
        StateViewMut::new(&mut xc).set(Slot::OmegaBarR, sig.omega_bar_d.as_slice());
        if self.uses_ii_observer() && cfg.compensate_parameters {
            // eps2(0) ≠ 0 (the aircraft starts at omega_bar = 0, omega_bar_r(0) = omega_bar_d(0)),
            // so phi(0) = theta_hat(0) − Gamma D^T eps(0) makes theta_hat(0) exact (§5.7).
            let sig = self.evaluate(meas, cmd, &xc, None);
            let g2 = Vector3::from(cfg.gamma2);
            let phi1 = th1 - cfg.gamma1 * mf.d1.transpose() * sig.eps1;
            let phi2 = th2 - g2.component_mul(&(mf.d2.transpose() * sig.eps2));
            let mut x = StateViewMut::new(&mut xc);
            x.set(Slot::Phi1, phi1.as_slice());
            x.set(Slot::Phi2, phi2.as_slice());
        }
        xc
    }

    /// Evaluate the controller: algebraic signals and, when `dxc` is given, the state
    /// derivative.
    #[inline]
    pub fn evaluate(
        &self,
        meas: &Measurements,
        cmd: &Commands,
        xc: &[f64],
        dxc: Option<&mut [f64]>,
    ) -> ControllerSignals {
        debug_assert_eq!(xc.len(), N_CTRL);
        let cfg = &self.config;
        let m = &meas.signals;
        let mf = regressors::evaluate_with(&self.airframe, m, meas.shared.as_ref());
        let sigma = Vector2::new(m.alpha, m.beta);
        let omega = mf.omega;
        let omega_bar = Vector2::new(omega[1], omega[2]);
        let delta = ActVector::from_column_slice(&m.delta);
        let k1 = Vector2::from(cfg.k1);
        let k2 = Vector3::from(cfg.k2);
        let a1 = Vector2::from(cfg.a1);
        let a2 = Vector3::from(cfg.a2);

        let x = StateView::new(xc);
        // State filter errors (7).
        let z1 = x.vec2(Slot::SigmaHat) - sigma;
        let z2 = x.vec3(Slot::OmegaHat) - omega;

        // Observer estimate: (9), (12) for the NCEA; a state for the CEA (54).
        let state5 = V5::from_column_slice(x.slot(Slot::Phi0));
        let eta_hat = if self.uses_ii_observer() {
            state5 - cfg.gamma0 * (mf.w1.transpose() * z1 + mf.w2.transpose() * z2)
        } else {
            state5
        };
        let eta_hat_used = if cfg.compensate_unsteady {
            eta_hat
        } else {
            V5::zeros()
        };

        // References (§5.5) and errors (2), (3), (24).
        let sigma_r = x.vec2(Slot::SigmaR);
        let sigma_r_dot = x.vec2(Slot::SigmaRDot);
        let (ps_r, ps_r_dot) = (x.scalar(Slot::PsR), x.scalar(Slot::PsRDot));
        let omega_bar_r = x.vec2(Slot::OmegaBarR);
        let omega_bar_r_dot = x.vec2(Slot::OmegaBarRDot);
        let xi1 = x.vec2(Slot::Xi1);
        let xi2 = x.vec3(Slot::Xi2);
        let e1 = sigma - sigma_r;
        let e2 = omega - Vector3::new(ps_r, omega_bar_r[0], omega_bar_r[1]);
        let eps1 = e1 - xi1;
        let eps2 = e2 - xi2;

        // Parameter estimates: (34), (39) for the NCEA; states for the CEA.
        let g2vec = Vector3::from(cfg.gamma2);
        let (theta1_hat, theta2_hat) = if !cfg.compensate_parameters {
            (Vector3::zeros(), Vector3::zeros())
        } else if self.uses_ii_observer() {
            (
                x.vec3(Slot::Phi1) + cfg.gamma1 * mf.d1.transpose() * eps1,
                x.vec3(Slot::Phi2) + g2vec.component_mul(&(mf.d2.transpose() * eps2)),
            )
        } else {
            (x.vec3(Slot::Phi1), x.vec3(Slot::Phi2))
        };

        // Virtual control (26): omega_bar_d = G1 [−f1 − W1 eta_hat − D1 theta1_hat + sigma_r_dot − A1 e1].
        let omega_bar_d = g1(
            &(-mf.f1 - mf.w1 * eta_hat_used - mf.d1 * theta1_hat + sigma_r_dot
                - a1.component_mul(&e1)),
        );

        // Control law (28): v = −f2 − W2 eta_hat − D2 theta2_hat + omega_r_dot − A2 e2 − G1barᵀ eps1.
        let omega_r_dot = Vector3::new(ps_r_dot, omega_bar_r_dot[0], omega_bar_r_dot[1]);
        let v = -mf.f2 - mf.w2 * eta_hat_used - mf.d2 * theta2_hat + omega_r_dot
            - a2.component_mul(&e2)
            - g1bar_t(&eps1);
        let w_s = effectiveness::surface_weight(m.alpha);
        let u_d_vec =
            effectiveness::allocate(&mf.g2, w_s, &v).unwrap_or_else(|| ActVector::repeat(f64::NAN));
        let mut u_d = [0.0; N_ACT];
        u_d.copy_from_slice(u_d_vec.as_slice());
        let mut u_c = [0.0; N_ACT];
        let mut u_c_dot = [0.0; N_ACT];
        u_c.copy_from_slice(x.slot(Slot::Uc));
        u_c_dot.copy_from_slice(x.slot(Slot::UcDot));

        let mut wbar1_dot = SVector::<f64, 10>::zeros();
        let mut wbar2_dot = SVector::<f64, 15>::zeros();
        wbar1_dot.copy_from_slice(x.slot(Slot::Wbar1Dot));
        wbar2_dot.copy_from_slice(x.slot(Slot::Wbar2Dot));

        if let Some(dx) = dxc {
            dx.fill(0.0);
            // State filter (7).
            let sigma_hat_dot = mf.f1 + mf.w1 * eta_hat + g1(&omega_bar) + mf.d1 * theta1_hat
                - k1.component_mul(&z1);
            let omega_hat_dot = mf.f2 + mf.w2 * eta_hat + mf.g2 * delta + mf.d2 * theta2_hat
                - k2.component_mul(&z2);
            StateViewMut::new(dx).set(Slot::SigmaHat, sigma_hat_dot.as_slice());
            StateViewMut::new(dx).set(Slot::OmegaHat, omega_hat_dot.as_slice());

            // Unsteady model known to the controller (§4.5): h(x) and B(sigma).
            let uc = unsteady::coefficients(m.alpha, &self.unsteady_model);
            let h = V5::from(unsteady::forcing(&uc, meas.alpha_dot, meas.beta_dot));
            // Row-major storage reshaped column-major gives the transposes directly.
            let wbar1_dot_t = wbar1_dot.reshape_generic(nalgebra::Const::<5>, nalgebra::Const::<2>);
            let wbar2_dot_t = wbar2_dot.reshape_generic(nalgebra::Const::<5>, nalgebra::Const::<3>);
            let obs = if self.uses_ii_observer() {
                // (15): phi0_dot.
                cfg.gamma0
                    * (wbar1_dot_t * z1
                        - mf.w1.transpose() * k1.component_mul(&z1)
                        - mf.w1.transpose() * z1
                        + wbar2_dot_t * z2
                        - mf.w2.transpose() * k2.component_mul(&z2)
                        - mf.w2.transpose() * z2)
                    + h
                    - uc.b * eta_hat
            } else {
                // (54): eta_hat_dot = h − B eta_hat − Wᵀ z.
                h - uc.b * eta_hat - mf.w1.transpose() * z1 - mf.w2.transpose() * z2
            };
            StateViewMut::new(dx).set(Slot::Phi0, obs.as_slice());

            // Regressor filter (14) on every element of W1 and W2 (only the NCEA uses it).
            if self.uses_ii_observer() {
                let rf: &SecondOrderFilter = &cfg.regressor_filter;
                // Row-major W1 and W2 (the slots' order): the columns of their transposes.
                let (w1t, w2t) = (mf.w1.transpose(), mf.w2.transpose());
                filter_slots(rf, xc, dx, Slot::Wbar1, Slot::Wbar1Dot, w1t.as_slice());
                filter_slots(rf, xc, dx, Slot::Wbar2, Slot::Wbar2Dot, w2t.as_slice());
            }

            // Estimators.
            if cfg.compensate_parameters {
                let (d1dot, d2dot) = self.d_dot(&mf, meas);
                let (p1, p2) = if self.uses_ii_observer() {
                    // (37), (41).
                    let p1 = cfg.gamma1
                        * (mf.d1.transpose() * (-g1bar(&eps2) + a1.component_mul(&eps1))
                            - d1dot.transpose() * eps1);
                    let p2 = g2vec.component_mul(
                        &(mf.d2.transpose() * (g1bar_t(&eps1) + a2.component_mul(&eps2))
                            - d2dot.transpose() * eps2),
                    );
                    (p1, p2)
                } else {
                    // (54).
                    (
                        cfg.gamma3 * mf.d1.transpose() * eps1,
                        Vector3::from(cfg.gamma4).component_mul(&(mf.d2.transpose() * eps2)),
                    )
                };
                let mut d = StateViewMut::new(dx);
                d.set(Slot::Phi1, p1.as_slice());
                d.set(Slot::Phi2, p2.as_slice());
            }

            // Virtual-control command filter (§5.5).
            let vf = &cfg.virtual_filter;
            for i in 0..2 {
                let (d, dd) = vf.derivative(omega_bar_r[i], omega_bar_r_dot[i], omega_bar_d[i]);
                StateViewMut::new(dx).slot(Slot::OmegaBarR)[i] = d;
                StateViewMut::new(dx).slot(Slot::OmegaBarRDot)[i] = dd;
            }

            // Command filter (29).
            let (d, dd) = self.command_filter.derivative(&u_c, &u_c_dot, &u_d);
            StateViewMut::new(dx).set(Slot::Uc, &d);
            StateViewMut::new(dx).set(Slot::UcDot, &dd);

            // Auxiliary filters (23), (30).
            let xi1_dot = -a1.component_mul(&xi1) + g1(&(omega_bar_r - omega_bar_d)) + g1bar(&xi2);
            let xi2_dot = -a2.component_mul(&xi2) + mf.g2 * (delta - u_d_vec);
            StateViewMut::new(dx).set(Slot::Xi1, xi1_dot.as_slice());
            StateViewMut::new(dx).set(Slot::Xi2, xi2_dot.as_slice());

            // Reference models (§5.5).
            let rf = &cfg.reference_filter;
            let sigma_d = [cmd.alpha_d, cmd.beta_d];
            filter_slots(rf, xc, dx, Slot::SigmaR, Slot::SigmaRDot, &sigma_d);
            filter_slots(rf, xc, dx, Slot::PsR, Slot::PsRDot, &[cmd.ps_d]);
        }

        ControllerSignals {
            model: mf,
            z1,
            z2,
            eta_hat,
            eta_hat_used,
            theta1_hat,
            theta2_hat,
            wbar1_dot,
            wbar2_dot,
            sigma_r,
            sigma_r_dot,
            ps_r,
            ps_r_dot,
            omega_bar_d,
            omega_bar_r,
            omega_bar_r_dot,
            e1,
            e2,
            xi1,
            xi2,
            eps1,
            eps2,
            v,
            w_s,
            u_d,
            u_c,
            u_c_dot,
        }
    }

    /// Total derivatives of D1, D2 (§5.8): `D1dot = dD1/dalpha alpha_dot + dD1/dbeta beta_dot +
    /// D1 (Qbar_dot/Qbar − Vt_dot/Vt)`, `D2dot = dD2/dalpha alpha_dot + D2 Qbar_dot/Qbar`,
    /// `Qbar_dot/Qbar = 2 Vt_dot/Vt + (drho/dh) h_dot / rho`. With `full_d_dot = false` only the
    /// alpha/beta terms are kept.
    pub fn d_dot(
        &self,
        mf: &ModelFunctions,
        meas: &Measurements,
    ) -> (Matrix2x3<f64>, Matrix3<f64>) {
        let m = &meas.signals;
        let mut d1dot = mf.dd1_dalpha * meas.alpha_dot + mf.dd1_dbeta * meas.beta_dot;
        let mut d2dot = mf.dd2_dalpha * meas.alpha_dot;
        if self.config.full_d_dot {
            let qbar_rate = 2.0 * meas.vt_dot / m.vt + mf.drho_dh * meas.h_dot / mf.rho;
            d1dot += mf.d1 * (qbar_rate - meas.vt_dot / m.vt);
            d2dot += mf.d2 * qbar_rate;
        }
        (d1dot, d2dot)
    }
}

/// A second-order filter on every state of `pos` (velocity states `vel`) driven by `inputs`
/// (one per state): writes the derivatives of both slots into `dx`.
fn filter_slots(
    filter: &SecondOrderFilter,
    xc: &[f64],
    dx: &mut [f64],
    pos: Slot,
    vel: Slot,
    inputs: &[f64],
) {
    let x = StateView::new(xc);
    let (p, v) = (x.slot(pos), x.slot(vel));
    debug_assert!(p.len() == inputs.len() && v.len() == inputs.len());
    let mut d = StateViewMut::new(dx);
    for (i, &u) in inputs.iter().enumerate() {
        let (dp, dv) = filter.derivative(p[i], v[i], u);
        d.slot(pos)[i] = dp;
        d.slot(vel)[i] = dv;
    }
}
