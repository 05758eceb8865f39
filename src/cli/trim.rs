//! `flightbench trim`.

use flightbench::model::{trim, Plant, TrimRequest, Uncertainty, ACTUATOR_NAMES};
use serde::Serialize;

#[derive(Debug, clap::Args)]
pub struct TrimArgs {
    /// Angle of attack [deg].
    #[arg(long, default_value_t = 7.5, allow_negative_numbers = true)]
    pub alpha_deg: f64,
    /// Altitude [m].
    #[arg(long, default_value_t = 5000.0)]
    pub altitude_m: f64,
    /// Airframe: a built-in name (`surrogate`, `f16-tp1538`), an airframe TOML file or a
    /// directory of tables (default: the built-in F-16/MATV-class surrogate).
    #[arg(long, value_name = "NAME|FILE|DIR")]
    pub airframe: Option<String>,
    /// True uncertainty offsets of the plant (MODEL.md §4.3), added to the nominal coefficients.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub d_cx: f64,
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub d_cy: f64,
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub d_cz: f64,
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub d_cl: f64,
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub d_cm: f64,
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub d_cn: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct TrimReport {
    airframe: String,
    altitude_m: f64,
    alpha_deg: f64,
    vt_m_s: f64,
    mach: f64,
    qbar_pa: f64,
    thrust_per_engine_n: f64,
    theta_deg: f64,
    phi_deg: f64,
    deflections_deg: std::collections::BTreeMap<&'static str, f64>,
    residuals: Residuals,
    newton_iterations: usize,
}

#[derive(Serialize)]
struct Residuals {
    vt_dot_m_s2: f64,
    alpha_dot_rad_s: f64,
    beta_dot_rad_s: f64,
    p_dot_rad_s2: f64,
    q_dot_rad_s2: f64,
    r_dot_rad_s2: f64,
}

pub fn run(args: &TrimArgs) -> anyhow::Result<i32> {
    let airframe = super::load_airframe(args.airframe.as_deref())?;
    let dc = Uncertainty {
        d_cx: args.d_cx,
        d_cy: args.d_cy,
        d_cz: args.d_cz,
        d_cl: args.d_cl,
        d_cm: args.d_cm,
        d_cn: args.d_cn,
    };
    let plant = Plant::with_uncertainty(airframe, dc);
    let req = TrimRequest {
        altitude_m: args.altitude_m,
        alpha_rad: args.alpha_deg.to_radians(),
    };
    let t = trim(&plant, &req)?;
    let air = flightbench::model::atmosphere::air(t.altitude_m);
    let r = t.residual;
    let report = TrimReport {
        airframe: plant.airframe.name.clone(),
        altitude_m: t.altitude_m,
        alpha_deg: args.alpha_deg,
        vt_m_s: t.vt_m_s,
        mach: t.vt_m_s / air.speed_of_sound_m_s,
        qbar_pa: t.qbar_pa,
        thrust_per_engine_n: t.thrust_n,
        theta_deg: t.theta_rad.to_degrees(),
        phi_deg: t.phi_rad.to_degrees(),
        deflections_deg: ACTUATOR_NAMES
            .iter()
            .zip(t.delta_rad)
            .map(|(n, d)| (*n, d.to_degrees()))
            .collect(),
        residuals: Residuals {
            vt_dot_m_s2: r[0],
            alpha_dot_rad_s: r[1],
            beta_dot_rad_s: r[2],
            p_dot_rad_s2: r[3],
            q_dot_rad_s2: r[4],
            r_dot_rad_s2: r[5],
        },
        newton_iterations: t.iterations,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(0);
    }
    println!(
        "Level trim of {} at h = {} m, alpha = {} deg",
        report.airframe, report.altitude_m, report.alpha_deg
    );
    println!("  Vt                {:>12.4} m/s", report.vt_m_s);
    println!("  Mach              {:>12.4}", report.mach);
    println!("  Qbar              {:>12.2} Pa", report.qbar_pa);
    println!("  thrust per engine {:>12.2} N", report.thrust_per_engine_n);
    println!("  theta             {:>12.4} deg", report.theta_deg);
    println!("  phi               {:>12.4} deg", report.phi_deg);
    println!("  deflections [deg]:");
    for (name, d) in ACTUATOR_NAMES.iter().zip(t.delta_rad) {
        println!("    {name:<4} {:>10.4}", d.to_degrees());
    }
    println!("  residuals (SI):");
    for (name, v) in ["Vt_dot", "alpha_dot", "beta_dot", "p_dot", "q_dot", "r_dot"]
        .iter()
        .zip(r)
    {
        println!("    {name:<10} {v:>11.3e}");
    }
    println!("  Newton iterations {}", report.newton_iterations);
    Ok(0)
}
