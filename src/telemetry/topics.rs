//! The topic registry: every channel of a flightbench MCAP file, its schema name and the binary
//! FileDescriptorSet of its schema record. A path such as `/plant/state.alpha_deg` (Foxglove's
//! message-path syntax) is the one name of a signal everywhere.

use super::proto;
use std::borrow::Cow;

/// One channel of the file.
#[derive(Debug, Clone)]
pub struct TopicInfo {
    pub topic: &'static str,
    /// Fully-qualified protobuf message name (the MCAP schema name).
    pub schema_name: &'static str,
    /// Binary FileDescriptorSet of the message's file and all its imports.
    pub descriptor_set: Cow<'static, [u8]>,
    /// Logged once per integration step (else: on events only).
    pub every_step: bool,
}

pub const PLANT_STATE: &str = "/plant/state";
pub const PLANT_AERO: &str = "/plant/aero";
pub const PLANT_ACTUATORS: &str = "/plant/actuators";
pub const PLANT_PROPULSION: &str = "/plant/propulsion";
pub const REFERENCE: &str = "/reference";
pub const CONTROL_OBSERVER: &str = "/control/observer";
pub const CONTROL_ESTIMATOR: &str = "/control/estimator";
pub const CONTROL_BACKSTEPPING: &str = "/control/backstepping";
pub const CONTROL_MANIFOLD: &str = "/control/manifold";
pub const METRICS: &str = "/metrics";
/// `foxglove.FrameTransform` world → aircraft, every step.
pub const TF: &str = "/tf";
/// `foxglove.SceneUpdate`: the aircraft shape (once) and the flight path (2 Hz).
pub const SCENE: &str = "/scene";
/// `foxglove.Log`: events and the end-of-run record.
pub const LOG: &str = "/log";

/// Number of topics logged at every integration step.
pub const N_STEP_TOPICS: usize = 11;

fn ours(topic: &'static str, schema_name: &'static str, fds: &'static [u8]) -> TopicInfo {
    TopicInfo {
        topic,
        schema_name,
        descriptor_set: Cow::Borrowed(fds),
        every_step: true,
    }
}

fn foxglove_topic<T: foxglove::Encode>(
    topic: &'static str,
    schema_name: &'static str,
    every_step: bool,
) -> TopicInfo {
    // The crate ships the schema of every well-known type; the name check pins the exact name.
    let data = T::get_schema()
        .filter(|s| s.name == schema_name && s.encoding == "protobuf")
        .map_or(Cow::Borrowed(&[][..]), |s| s.data);
    TopicInfo {
        topic,
        schema_name,
        descriptor_set: data,
        every_step,
    }
}

/// All topics in channel order: the per-step topics first, then `/scene` and `/log`.
pub fn all() -> Vec<TopicInfo> {
    vec![
        ours(
            PLANT_STATE,
            "flightbench.v1.PlantState",
            proto::PLANT_STATE_FDS,
        ),
        ours(
            PLANT_AERO,
            "flightbench.v1.PlantAero",
            proto::PLANT_AERO_FDS,
        ),
        ours(
            PLANT_ACTUATORS,
            "flightbench.v1.PlantActuators",
            proto::PLANT_ACTUATORS_FDS,
        ),
        ours(
            PLANT_PROPULSION,
            "flightbench.v1.PlantPropulsion",
            proto::PLANT_PROPULSION_FDS,
        ),
        ours(REFERENCE, "flightbench.v1.Reference", proto::REFERENCE_FDS),
        ours(
            CONTROL_OBSERVER,
            "flightbench.v1.Observer",
            proto::OBSERVER_FDS,
        ),
        ours(
            CONTROL_ESTIMATOR,
            "flightbench.v1.Estimator",
            proto::ESTIMATOR_FDS,
        ),
        ours(
            CONTROL_BACKSTEPPING,
            "flightbench.v1.Backstepping",
            proto::BACKSTEPPING_FDS,
        ),
        ours(
            CONTROL_MANIFOLD,
            "flightbench.v1.Manifold",
            proto::MANIFOLD_FDS,
        ),
        ours(
            METRICS,
            "flightbench.v1.RunningMetrics",
            proto::RUNNING_METRICS_FDS,
        ),
        foxglove_topic::<foxglove::messages::FrameTransform>(TF, "foxglove.FrameTransform", true),
        foxglove_topic::<foxglove::messages::SceneUpdate>(SCENE, "foxglove.SceneUpdate", false),
        foxglove_topic::<foxglove::messages::Log>(LOG, "foxglove.Log", false),
    ]
}
