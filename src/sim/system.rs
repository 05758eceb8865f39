//! The `System` abstraction: a continuous-time system with a flat state vector.
//!
//! A system is code; the state lives outside it (in the integrator loop), so a simulation can be
//! forked by copying its state vector. The integrator knows nothing about the physics.

/// A continuous-time system `x_dot = f(t, x)` with `N` states.
pub trait System<const N: usize> {
    /// Names (with units) of the state entries, in vector order.
    fn state_names(&self) -> [&'static str; N];

    /// The state derivative at time `t` [s].
    fn derivative(&self, t: f64, x: &[f64; N], dx: &mut [f64; N]);

    /// Called after each completed integration step (e.g. quaternion renormalisation, MODEL.md §7).
    fn post_step(&self, _x: &mut [f64; N]) {}
}
