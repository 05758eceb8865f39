//! The integrator loop: fixed-step RK4 on the time base `t_k = k·h` (MODEL.md §7: never
//! accumulated by repeated addition), with an observer called at every sample and divergence
//! detection that stops the run with a typed reason.

use super::divergence::{Divergence, Envelope};
use super::rk4::rk4_step_with_output;
use super::system::System;

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutcome {
    /// Number of completed RK4 steps.
    pub steps: usize,
    /// Time of the last sample \[s\].
    pub t_end_s: f64,
    /// `Some` when the run left the envelope (the last sample is the offending one).
    pub divergence: Option<Divergence>,
    /// `true` when the run was stopped on request before its end ([`simulate_until`]).
    pub interrupted: bool,
}

/// Integrate `sys` from `x` (in place) for `n_steps` steps of `h`. The observer sees every
/// sample `(k, t_k, x_k, output_k)` for k = 0..=n_steps (N + 1 samples, MODEL.md §9) before the
/// step from it is taken; the output comes from the step's own first stage. With an envelope,
/// each sample is checked first and a divergence stops the run after the offending sample was
/// observed.
pub fn simulate<S, const N: usize>(
    sys: &S,
    x: &mut [f64; N],
    h: f64,
    n_steps: usize,
    envelope: Option<&Envelope>,
    observer: impl FnMut(usize, f64, &[f64; N], &S::Output),
) -> RunOutcome
where
    S: System<N>,
{
    simulate_until(sys, x, h, n_steps, envelope, || false, observer)
}

/// [`simulate`], asking `stop` before each sample: when it answers `true` the run ends there
/// (after the last observed sample) with [`RunOutcome::interrupted`] set.
pub fn simulate_until<S, const N: usize>(
    sys: &S,
    x: &mut [f64; N],
    h: f64,
    n_steps: usize,
    envelope: Option<&Envelope>,
    mut stop: impl FnMut() -> bool,
    mut observer: impl FnMut(usize, f64, &[f64; N], &S::Output),
) -> RunOutcome
where
    S: System<N>,
{
    let names = sys.state_names();
    for k in 0..=n_steps {
        if k > 0 && stop() {
            return RunOutcome {
                steps: k - 1,
                t_end_s: (k - 1) as f64 * h,
                divergence: None,
                interrupted: true,
            };
        }
        let t = k as f64 * h;
        let snapshot = *x;
        let output = if k < n_steps {
            rk4_step_with_output(sys, t, x, h)
        } else {
            let mut dx = [0.0; N];
            sys.evaluate(t, x, &mut dx)
        };
        observer(k, t, &snapshot, &output);
        if let Some(env) = envelope {
            if let Some(reason) = env.check(&snapshot, &names) {
                *x = snapshot;
                return RunOutcome {
                    steps: k,
                    t_end_s: t,
                    divergence: Some(Divergence { reason, t_s: t }),
                    interrupted: false,
                };
            }
        }
    }
    RunOutcome {
        steps: n_steps,
        t_end_s: n_steps as f64 * h,
        divergence: None,
        interrupted: false,
    }
}

/// Number of steps of size `h` in `duration` (rounded, so 30 s / 5 ms = 6000 exactly).
pub fn steps_for(duration_s: f64, h: f64) -> usize {
    (duration_s / h).round().max(0.0) as usize
}
