//! Thrust vectoring: exact nozzle forces and moments (MODEL.md §2.2, §2.3) and their
//! linearisation (§3.2).
//!
//! Two engines, thrust `T` each, nozzle exits at `r_k = [−xT, y_k, 0]` with `y_l = −yT/2`,
//! `y_r = +yT/2`. Nozzle k deflects the jet by `dy_k` (yaw) and `dz_k` (pitch):
//! `F_k = T [cos dy cos dz, sin dy, −cos dy sin dz]`. The plant always uses the exact form; the
//! controller's effectiveness matrix G2 uses the linear one (the remainder is an unmodelled
//! disturbance, MODEL.md §2.6).

use super::airframe::Airframe;
use nalgebra::Vector3;

/// Body-axis force \[N\] and moment \[N m\] of both nozzles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustWrench {
    pub force: Vector3<f64>,
    pub moment: Vector3<f64>,
}

/// Exact nozzle force `F_T = Σ_k T [cos dy_k cos dz_k, sin dy_k, −cos dy_k sin dz_k]` (§2.2) and
/// moment `r_k × F_k` (§2.3): `L_T = Σ −y_k T cos dy sin dz`, `M_T = Σ −xT T cos dy sin dz`,
/// `N_T = Σ (−xT T sin dy − y_k T cos dy cos dz)`.
#[inline]
pub fn exact(af: &Airframe, thrust_n: f64, dyl: f64, dyr: f64, dzl: f64, dzr: f64) -> ThrustWrench {
    let mut force = Vector3::zeros();
    let mut moment = Vector3::zeros();
    for (y_k, dy, dz) in [(-0.5 * af.y_t, dyl, dzl), (0.5 * af.y_t, dyr, dzr)] {
        let (sy, cy) = dy.sin_cos();
        let (sz, cz) = dz.sin_cos();
        let fx = thrust_n * cy * cz;
        let fy = thrust_n * sy;
        let fz = -thrust_n * cy * sz;
        force += Vector3::new(fx, fy, fz);
        // r × F with r = [−xT, y_k, 0]: [y_k Fz, xT Fz, −xT Fy − y_k Fx].
        moment += Vector3::new(y_k * fz, af.x_t * fz, -af.x_t * fy - y_k * fx);
    }
    ThrustWrench { force, moment }
}

/// Linearisation about `dy = dz = 0` (§3.2): `F_T ≈ [2T, T (dyl + dyr), −T (dzl + dzr)]`,
/// `L_T ≈ (T yT/2)(dzl − dzr)`, `M_T ≈ −T xT (dzl + dzr)`, `N_T ≈ −T xT (dyl + dyr)`.
#[inline]
pub fn linear(
    af: &Airframe,
    thrust_n: f64,
    dyl: f64,
    dyr: f64,
    dzl: f64,
    dzr: f64,
) -> ThrustWrench {
    let t = thrust_n;
    ThrustWrench {
        force: Vector3::new(2.0 * t, t * (dyl + dyr), -t * (dzl + dzr)),
        moment: Vector3::new(
            t * 0.5 * af.y_t * (dzl - dzr),
            -t * af.x_t * (dzl + dzr),
            -t * af.x_t * (dyl + dyr),
        ),
    }
}
