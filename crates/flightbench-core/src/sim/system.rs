//! The `System` abstraction: a continuous-time system with a flat state vector and named outputs.
//!
//! A system is code; the state lives outside it (in the integrator loop), so a simulation can be
//! forked by copying its state vector. The integrator knows nothing about the physics.

/// A continuous-time system `x_dot = f(t, x)` with `N` states and an output record.
pub trait System<const N: usize> {
    /// What the system reports at a sample (e.g. a full telemetry frame); `()` if nothing.
    type Output;

    /// Names (with units) of the state entries, in vector order.
    fn state_names(&self) -> [&'static str; N];

    /// The state derivative at time `t` \[s\].
    fn derivative(&self, t: f64, x: &[f64; N], dx: &mut [f64; N]);

    /// Outputs at `(t, x)`, writing the derivative too. The integrator uses this for the first
    /// RK4 stage, which is evaluated at the sample point `(t_k, x_k)` anyway, so observing a run
    /// costs no extra evaluation.
    fn evaluate(&self, t: f64, x: &[f64; N], dx: &mut [f64; N]) -> Self::Output;

    /// Called after each completed integration step (e.g. quaternion renormalisation, MODEL.md §7).
    fn post_step(&self, _x: &mut [f64; N]) {}
}
