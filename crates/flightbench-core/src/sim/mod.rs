//! Simulation: the `System` abstraction, the one RK4 integrator, the integrator loop with
//! divergence detection, and the systems the bench integrates (MODEL.md §7).
//!
//! No I/O happens here; sinks observe samples through the loop's observer.

pub mod closed_loop;
pub mod divergence;
pub mod open_loop;
pub mod profile;
pub mod rk4;
pub mod run;
pub mod runner;
pub mod scenario;
pub mod system;

pub use divergence::{Divergence, DivergenceReason, Envelope};
pub use open_loop::OpenLoop;
pub use rk4::{rk4_step, DEFAULT_STEP_S};
pub use run::{simulate, simulate_until, steps_for, RunOutcome};
pub use system::System;
