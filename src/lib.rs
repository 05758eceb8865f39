//! flightbench — a test bench for noncertainty-equivalent (I&I) adaptive backstepping attitude
//! control of a thrust-vectoring fighter with unsteady aerodynamics and actuator limits
//! (Zhou et al., 2021).
//!
//! This crate is the umbrella over the workspace and holds what only the binary needs beside
//! it (the paper's conclusions, [`paper`]). The layers, each its own crate:
//!
//! * [`flightbench_core`] — physics, control, simulation, metrics, configuration (no I/O);
//! * [`flightbench_io`] — the output rule, protected files, stop signals;
//! * [`flightbench_telemetry`] — MCAP telemetry, golden traces, the live view;
//! * [`flightbench_campaign`] — Monte Carlo campaigns, the worst-case search, the report.
//!
//! ```
//! use flightbench::model::{trim, Airframe, Plant, TrimRequest};
//! let plant = Plant::new(Airframe::builtin());
//! let t = trim(&plant, &TrimRequest::default()).unwrap();
//! assert!((t.vt_m_s - 139.2398).abs() < 1e-3); // MODEL.md §6 check value
//! ```

pub use flightbench_campaign as campaign;
pub use flightbench_campaign::plot;
pub use flightbench_core::{config, control, metrics, model, registry, sim};
pub use flightbench_io::{clobber, signals};
pub use flightbench_telemetry as telemetry;
pub use flightbench_telemetry::golden;

pub mod paper;
