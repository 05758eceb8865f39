//! The plant alone as a [`System`]: inputs given as a function of time (open loop).

use super::system::System;
use crate::model::plant::{idx, Plant, PlantEval, PlantInput, PlantState, N_PLANT, STATE_NAMES};

/// The plant driven by a prescribed input schedule.
pub struct OpenLoop<F: Fn(f64) -> PlantInput> {
    pub plant: Plant,
    pub input: F,
}

impl<F: Fn(f64) -> PlantInput> System<N_PLANT> for OpenLoop<F> {
    type Output = PlantEval;

    fn state_names(&self) -> [&'static str; N_PLANT] {
        STATE_NAMES
    }

    fn derivative(&self, t: f64, x: &[f64; N_PLANT], dx: &mut [f64; N_PLANT]) {
        let s = PlantState::from_slice(x);
        let d = self.plant.derivative(&s, &(self.input)(t));
        d.write_to(dx);
    }

    fn evaluate(&self, t: f64, x: &[f64; N_PLANT], dx: &mut [f64; N_PLANT]) -> PlantEval {
        let s = PlantState::from_slice(x);
        let e = self.plant.evaluate(&s, &(self.input)(t));
        e.dx.write_to(dx);
        e
    }

    fn post_step(&self, x: &mut [f64; N_PLANT]) {
        renormalise_quaternion(x);
    }
}

/// Renormalise the attitude quaternion stored in a state vector (MODEL.md §7).
#[inline]
pub(crate) fn renormalise_quaternion(x: &mut [f64]) {
    let q = &mut x[idx::QUAT..idx::QUAT + 4];
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if n > 0.0 && n.is_finite() {
        for v in q.iter_mut() {
            *v /= n;
        }
    }
}
