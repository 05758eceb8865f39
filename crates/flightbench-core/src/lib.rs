//! flightbench-core — the physics core of flightbench: the aircraft (atmosphere, aerodynamics
//! with its unsteady states, thrust vectoring, actuators, rigid body), the I&I adaptive
//! backstepping law and its certainty-equivalent baseline, the one integrator loop, the
//! metrics and the validated configuration (scenarios, airframes, tables).
//!
//! The mathematical specification is `docs/MODEL.md` (cited by section and equation number in
//! every doc comment). This crate writes nothing: it has no telemetry, campaign or file
//! output, and it depends on no serialisation format beyond the TOML of its own inputs.
//!
//! ```
//! use flightbench_core::model::{trim, Airframe, Plant, TrimRequest};
//! let plant = Plant::new(Airframe::builtin());
//! let t = trim(&plant, &TrimRequest::default()).unwrap();
//! assert!((t.vt_m_s - 139.2398).abs() < 1e-3); // MODEL.md §6 check value
//! ```

pub mod config;
pub mod control;
pub mod format;
pub mod metrics;
pub mod model;
pub mod registry;
pub mod sim;
