//! flightbench — a test bench for noncertainty-equivalent (I&I) adaptive backstepping attitude
//! control of a thrust-vectoring fighter with unsteady aerodynamics and actuator limits
//! (Zhou et al., 2021).
//!
//! The mathematical specification is `MODEL.md` (cited by section and equation number in every
//! doc comment). The aircraft is a documented **surrogate**: the paper's wind-tunnel tables are
//! not public, so the aerodynamic model is the analytic one of MODEL.md §4.
//!
//! ```
//! use flightbench::model::{trim, Airframe, Plant, TrimRequest};
//! let plant = Plant::new(Airframe::builtin());
//! let t = trim(&plant, &TrimRequest::default()).unwrap();
//! assert!((t.vt_m_s - 139.2398).abs() < 1e-3); // MODEL.md §6 check value
//! ```

pub mod campaign;
pub mod clobber;
pub mod config;
pub mod control;
pub mod golden;
pub mod metrics;
pub mod model;
pub mod paper;
pub mod plot;
pub mod registry;
pub mod signals;
pub mod sim;
pub mod telemetry;
