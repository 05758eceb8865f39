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

/// The message path of every state of the closed-loop state vector (MODEL.md §7), in vector
/// order: plant states 0–24, then the controller's 95 (`control::layout`). Each path's logged
/// value is the state itself, in SI units, bit for bit.
pub fn state_vector_paths() -> Vec<String> {
    use crate::model::airframe::ACTUATOR_NAMES as ACTUATORS;
    fn push_n(p: &mut Vec<String>, base: &str, n: usize) {
        for i in 0..n {
            p.push(format!("{base}[{i}]"));
        }
    }
    let mut p: Vec<String> = Vec::with_capacity(crate::sim::closed_loop::N_CLOSED);
    for f in [
        "vt_m_s",
        "alpha_rad",
        "beta_rad",
        "p_rad_s",
        "q_rad_s",
        "r_rad_s",
        "q0",
        "q1",
        "q2",
        "q3",
        "north_m",
        "east_m",
        "altitude_m",
    ] {
        p.push(format!("{PLANT_STATE}.{f}"));
    }
    push_n(&mut p, &format!("{PLANT_AERO}.true_eta"), 5);
    for a in ACTUATORS {
        p.push(format!("{PLANT_ACTUATORS}.{a}.position_rad"));
    }
    let obs = CONTROL_OBSERVER;
    push_n(&mut p, &format!("{obs}.sigma_hat_rad"), 2);
    push_n(&mut p, &format!("{obs}.omega_hat_rad_s"), 3);
    push_n(&mut p, &format!("{obs}.phi0"), 5);
    push_n(&mut p, &format!("{obs}.wbar1"), 10);
    push_n(&mut p, &format!("{obs}.wbar2"), 15);
    push_n(&mut p, &format!("{obs}.wbar1_dot"), 10);
    push_n(&mut p, &format!("{obs}.wbar2_dot"), 15);
    push_n(&mut p, &format!("{CONTROL_ESTIMATOR}.phi1"), 3);
    push_n(&mut p, &format!("{CONTROL_ESTIMATOR}.phi2"), 3);
    push_n(&mut p, &format!("{REFERENCE}.omega_bar_r_rad_s"), 2);
    push_n(&mut p, &format!("{REFERENCE}.omega_bar_r_dot_rad_s2"), 2);
    for a in ACTUATORS {
        p.push(format!("{PLANT_ACTUATORS}.{a}.u_c_rad"));
    }
    for a in ACTUATORS {
        p.push(format!("{PLANT_ACTUATORS}.{a}.u_c_dot_rad_s"));
    }
    push_n(&mut p, &format!("{CONTROL_BACKSTEPPING}.xi1_rad"), 2);
    push_n(&mut p, &format!("{CONTROL_BACKSTEPPING}.xi2_rad_s"), 3);
    push_n(&mut p, &format!("{REFERENCE}.sigma_r_rad"), 2);
    p.push(format!("{REFERENCE}.ps_r_rad_s"));
    push_n(&mut p, &format!("{REFERENCE}.sigma_r_dot_rad_s"), 2);
    p.push(format!("{REFERENCE}.ps_r_dot_rad_s2"));
    p
}
