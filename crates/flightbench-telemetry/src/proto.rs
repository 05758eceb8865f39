//! Generated protobuf types of `schemas/flightbench/v1/*.proto` (package `flightbench.v1`) and
//! the binary FileDescriptorSet of each message. Do not edit: `build.rs` generates the code with
//! `prost-build` from the schemas compiled by `protox`.
//!
//! Only [`super::convert`] and the writer fill these types; the rest of the crate never touches
//! wire types.

#![allow(missing_docs, clippy::all, clippy::pedantic, rustdoc::all)]

include!(concat!(env!("OUT_DIR"), "/flightbench.v1.rs"));

/// The FileDescriptorSet (the message's file and all its imports, no source info) of a
/// generated message, by fully-qualified name.
macro_rules! descriptor_set {
    ($name:literal) => {
        include_bytes!(concat!(env!("OUT_DIR"), "/", $name, ".fds"))
    };
}

pub(crate) const PLANT_STATE_FDS: &[u8] = descriptor_set!("flightbench.v1.PlantState");
pub(crate) const PLANT_AERO_FDS: &[u8] = descriptor_set!("flightbench.v1.PlantAero");
pub(crate) const PLANT_ACTUATORS_FDS: &[u8] = descriptor_set!("flightbench.v1.PlantActuators");
pub(crate) const PLANT_PROPULSION_FDS: &[u8] = descriptor_set!("flightbench.v1.PlantPropulsion");
pub(crate) const REFERENCE_FDS: &[u8] = descriptor_set!("flightbench.v1.Reference");
pub(crate) const OBSERVER_FDS: &[u8] = descriptor_set!("flightbench.v1.Observer");
pub(crate) const ESTIMATOR_FDS: &[u8] = descriptor_set!("flightbench.v1.Estimator");
pub(crate) const BACKSTEPPING_FDS: &[u8] = descriptor_set!("flightbench.v1.Backstepping");
pub(crate) const MANIFOLD_FDS: &[u8] = descriptor_set!("flightbench.v1.Manifold");
pub(crate) const RUNNING_METRICS_FDS: &[u8] = descriptor_set!("flightbench.v1.RunningMetrics");
