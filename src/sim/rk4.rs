//! The one integrator: classical fixed-step fourth-order Runge–Kutta (MODEL.md §7).
//!
//! Method coefficients are data (the Butcher tableau below). The step is written once; the closed
//! loop and every open-loop test use it.

use super::system::System;

/// Default step of the bench, 5 ms (MODEL.md §7).
pub const DEFAULT_STEP_S: f64 = 0.005;

/// Butcher tableau of classical RK4: nodes `c`, weights `b` (the `a` matrix is the subdiagonal
/// `a[i][i-1] = c[i]`).
pub const RK4_C: [f64; 4] = [0.0, 0.5, 0.5, 1.0];
pub const RK4_B: [f64; 4] = [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0];

/// One RK4 step of size `h` from `(t, x)`, in place; `post_step` is applied afterwards.
/// Allocation-free: the stage derivatives live on the stack.
#[inline]
pub fn rk4_step<S: System<N>, const N: usize>(sys: &S, t: f64, x: &mut [f64; N], h: f64) {
    let mut k = [[0.0; N]; 4];
    let mut xs = *x;
    sys.derivative(t, &xs, &mut k[0]);
    for stage in 1..4 {
        let a = RK4_C[stage] * h;
        let prev = k[stage - 1];
        for i in 0..N {
            xs[i] = x[i] + a * prev[i];
        }
        sys.derivative(t + a, &xs, &mut k[stage]);
    }
    for i in 0..N {
        x[i] +=
            h * (RK4_B[0] * k[0][i] + RK4_B[1] * k[1][i] + RK4_B[2] * k[2][i] + RK4_B[3] * k[3][i]);
    }
    sys.post_step(x);
}
