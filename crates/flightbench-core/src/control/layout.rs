//! Layout of the controller's part of the closed-loop state vector (MODEL.md §7: 95 states),
//! produced from the signal registry ([`crate::registry`]): every state is addressed by its
//! registry slot through [`StateView`] / [`StateViewMut`], never by an offset kept here, so
//! reordering the registry moves them all.
//!
//! | slot | size | content (NCEA) | CEA (54) |
//! |---|---|---|---|
//! | `SigmaHat` | 2 | state filter sigma_hat (7) | same |
//! | `OmegaHat` | 3 | state filter omega_hat (7) | same |
//! | `Phi0` | 5 | observer state phi0 (15) | eta_hat |
//! | `Wbar1`, `Wbar2` | 10, 15 | regressor filter (14) outputs, row-major | unused |
//! | `Wbar1Dot`, `Wbar2Dot` | 10, 15 | their derivatives | unused |
//! | `Phi1` | 3 | estimator state phi1 (37) | theta1_hat |
//! | `Phi2` | 3 | estimator state phi2 (41) | theta2_hat |
//! | `OmegaBarR` | 2 | virtual-control command filter output [qs_r, rs_r] | same |
//! | `OmegaBarRDot` | 2 | its derivative | same |
//! | `Uc` | 7 | command filter (29) output | same |
//! | `UcDot` | 7 | its derivative | same |
//! | `Xi1` | 2 | auxiliary filter (23) | same |
//! | `Xi2` | 3 | auxiliary filter (30) | same |
//! | `SigmaR`, `PsR` | 2, 1 | reference models [alpha_r, beta_r], ps_r | same |
//! | `SigmaRDot`, `PsRDot` | 2, 1 | their derivatives | same |

use crate::registry::{self, Slot, N_PLANT_STATES};

/// Offset of a slot in the controller's part of the vector (registry order).
const fn at(slot: Slot) -> usize {
    slot.offset() - N_PLANT_STATES
}

/// Number of controller states.
pub const N_CTRL: usize = registry::N_STATES - N_PLANT_STATES;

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
