//! Layout of the controller's part of the closed-loop state vector (MODEL.md §7: 95 states),
//! produced from the signal registry ([`crate::registry`]): the offsets below are the registry's
//! slots, so reordering the registry moves them all.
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

use crate::registry::{self, Slot, N_PLANT_STATES};

/// Offset of a slot in the controller's part of the vector (registry order).
const fn at(slot: Slot) -> usize {
    slot.offset() - N_PLANT_STATES
}

pub const SIGMA_HAT: usize = at(Slot::SigmaHat);
pub const OMEGA_HAT: usize = at(Slot::OmegaHat);
pub const PHI0: usize = at(Slot::Phi0);
/// W1 (10) then W2 (15).
pub const WBAR: usize = at(Slot::Wbar1);
pub const WBAR_DOT: usize = at(Slot::Wbar1Dot);
pub const PHI1: usize = at(Slot::Phi1);
pub const PHI2: usize = at(Slot::Phi2);
pub const OMEGA_BAR_R: usize = at(Slot::OmegaBarR);
pub const OMEGA_BAR_R_DOT: usize = at(Slot::OmegaBarRDot);
pub const U_C: usize = at(Slot::Uc);
pub const U_C_DOT: usize = at(Slot::UcDot);
pub const XI1: usize = at(Slot::Xi1);
pub const XI2: usize = at(Slot::Xi2);
/// `[alpha_r, beta_r, ps_r]`: sigma_r (2) then ps_r.
pub const REF: usize = at(Slot::SigmaR);
pub const REF_DOT: usize = at(Slot::SigmaRDot);
/// Number of controller states.
pub const N_CTRL: usize = registry::N_STATES - N_PLANT_STATES;
/// Number of regressor elements filtered by (14): 10 of W1 and 15 of W2.
pub const N_W: usize = Slot::Wbar1.size() + Slot::Wbar2.size();

// The grouped slots the controller addresses as one block are adjacent in the registry.
const _: () = {
    assert!(at(Slot::Wbar2) == WBAR + Slot::Wbar1.size());
    assert!(at(Slot::Wbar2Dot) == WBAR_DOT + Slot::Wbar1Dot.size());
    assert!(WBAR_DOT == WBAR + N_W);
    assert!(at(Slot::PsR) == REF + 2 && at(Slot::PsRDot) == REF_DOT + 2);
    assert!(REF_DOT == REF + 3);
};

/// Names of the controller states, in vector order (from the registry).
pub fn state_names() -> [&'static str; N_CTRL] {
    const ALL: [&str; registry::N_STATES] = registry::first_state_names();
    let mut out = [""; N_CTRL];
    out.copy_from_slice(&ALL[N_PLANT_STATES..]);
    out
}

/// Named read view of the controller's state vector: each registry slot by name, never by
/// offset arithmetic.
#[derive(Debug, Clone, Copy)]
pub struct StateView<'a>(&'a [f64]);

impl<'a> StateView<'a> {
    /// View `xc` (the controller's [`N_CTRL`] states).
    pub fn new(xc: &'a [f64]) -> Self {
        debug_assert_eq!(xc.len(), N_CTRL);
        Self(xc)
    }

    /// The states of `slot`.
    #[inline]
    pub fn slot(self, slot: Slot) -> &'a [f64] {
        let o = at(slot);
        &self.0[o..o + slot.size()]
    }

    /// A two-state slot as a vector.
    #[inline]
    pub fn vec2(self, slot: Slot) -> nalgebra::Vector2<f64> {
        nalgebra::Vector2::from_column_slice(self.slot(slot))
    }

    /// A three-state slot as a vector.
    #[inline]
    pub fn vec3(self, slot: Slot) -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::from_column_slice(self.slot(slot))
    }

    /// A one-state slot.
    #[inline]
    pub fn scalar(self, slot: Slot) -> f64 {
        self.slot(slot)[0]
    }
}

/// Named write view of the controller's state vector or its derivative.
#[derive(Debug)]
pub struct StateViewMut<'a>(&'a mut [f64]);

impl<'a> StateViewMut<'a> {
    /// View `xc` (the controller's [`N_CTRL`] states or their derivatives).
    pub fn new(xc: &'a mut [f64]) -> Self {
        debug_assert_eq!(xc.len(), N_CTRL);
        Self(xc)
    }

    /// The states of `slot`, to write.
    #[inline]
    pub fn slot(&mut self, slot: Slot) -> &mut [f64] {
        let o = at(slot);
        &mut self.0[o..o + slot.size()]
    }

    /// Write `values` (exactly the slot's length) into `slot`.
    #[inline]
    pub fn set(&mut self, slot: Slot, values: &[f64]) {
        self.slot(slot).copy_from_slice(values);
    }
}
