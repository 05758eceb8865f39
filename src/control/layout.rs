//! Layout of the controller's part of the closed-loop state vector (MODEL.md §7: 95 states).
//!
//! | offset | size | content (NCEA) | CEA (54) |
//! |---|---|---|---|
//! | `SIGMA_HAT` | 2 | state filter sigma_hat (7) | same |
//! | `OMEGA_HAT` | 3 | state filter omega_hat (7) | same |
//! | `PHI0` | 5 | observer state phi0 (15) | eta_hat |
//! | `WBAR` | 25 | regressor filter (14) outputs: W1 row-major, then W2 | unused |
//! | `WBAR_DOT` | 25 | their derivatives | unused |
//! | `PHI1` | 3 | estimator state phi1 (37) | theta1_hat |
//! | `PHI2` | 3 | estimator state phi2 (41) | theta2_hat |
//! | `OMEGA_BAR_R` | 2 | virtual-control command filter output [qs_r, rs_r] | same |
//! | `OMEGA_BAR_R_DOT` | 2 | its derivative | same |
//! | `U_C` | 7 | command filter (29) output | same |
//! | `U_C_DOT` | 7 | its derivative | same |
//! | `XI1` | 2 | auxiliary filter (23) | same |
//! | `XI2` | 3 | auxiliary filter (30) | same |
//! | `REF` | 3 | reference models [alpha_r, beta_r, ps_r] | same |
//! | `REF_DOT` | 3 | their derivatives | same |

pub const SIGMA_HAT: usize = 0;
pub const OMEGA_HAT: usize = 2;
pub const PHI0: usize = 5;
pub const WBAR: usize = 10;
pub const WBAR_DOT: usize = 35;
pub const PHI1: usize = 60;
pub const PHI2: usize = 63;
pub const OMEGA_BAR_R: usize = 66;
pub const OMEGA_BAR_R_DOT: usize = 68;
pub const U_C: usize = 70;
pub const U_C_DOT: usize = 77;
pub const XI1: usize = 84;
pub const XI2: usize = 86;
pub const REF: usize = 89;
pub const REF_DOT: usize = 92;
/// Number of controller states.
pub const N_CTRL: usize = 95;
/// Number of regressor elements filtered by (14): 10 of W1 and 15 of W2.
pub const N_W: usize = 25;

/// Names of the controller states, in vector order.
pub fn state_names() -> [&'static str; N_CTRL] {
    #[rustfmt::skip]
    const NAMES: [&str; N_CTRL] = [
        "sigma_hat_alpha", "sigma_hat_beta", "omega_hat_ps", "omega_hat_qs", "omega_hat_rs",
        "phi0_0", "phi0_1", "phi0_2", "phi0_3", "phi0_4",
        "wbar1_00", "wbar1_01", "wbar1_02", "wbar1_03", "wbar1_04",
        "wbar1_10", "wbar1_11", "wbar1_12", "wbar1_13", "wbar1_14",
        "wbar2_00", "wbar2_01", "wbar2_02", "wbar2_03", "wbar2_04",
        "wbar2_10", "wbar2_11", "wbar2_12", "wbar2_13", "wbar2_14",
        "wbar2_20", "wbar2_21", "wbar2_22", "wbar2_23", "wbar2_24",
        "wbar1_dot_00", "wbar1_dot_01", "wbar1_dot_02", "wbar1_dot_03", "wbar1_dot_04",
        "wbar1_dot_10", "wbar1_dot_11", "wbar1_dot_12", "wbar1_dot_13", "wbar1_dot_14",
        "wbar2_dot_00", "wbar2_dot_01", "wbar2_dot_02", "wbar2_dot_03", "wbar2_dot_04",
        "wbar2_dot_10", "wbar2_dot_11", "wbar2_dot_12", "wbar2_dot_13", "wbar2_dot_14",
        "wbar2_dot_20", "wbar2_dot_21", "wbar2_dot_22", "wbar2_dot_23", "wbar2_dot_24",
        "phi1_0", "phi1_1", "phi1_2", "phi2_0", "phi2_1", "phi2_2",
        "qs_r", "rs_r", "qs_r_dot", "rs_r_dot",
        "uc_da", "uc_de", "uc_dr", "uc_dyl", "uc_dyr", "uc_dzl", "uc_dzr",
        "uc_dot_da", "uc_dot_de", "uc_dot_dr", "uc_dot_dyl", "uc_dot_dyr", "uc_dot_dzl", "uc_dot_dzr",
        "xi1_alpha", "xi1_beta", "xi2_ps", "xi2_qs", "xi2_rs",
        "alpha_r", "beta_r", "ps_r", "alpha_r_dot", "beta_r_dot", "ps_r_dot",
    ];
    NAMES
}
