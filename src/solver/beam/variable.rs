//! The fast path's variable step (`docs/numerics.md` §7): the step plan of the lumped fast
//! path ([`crate::solver::lumped`]'s `StepPlan`: the fine step from just before each abrupt
//! change of the forcing until the contact mode has rung down, a coarse step of whole fine
//! steps elsewhere) on the beam, and the coefficients of every pair of step sizes (last, next)
//! it can take, precomputed so that the time loop allocates nothing: the rail propagator on
//! uneven steps ([`Propagator::uneven`]) and the implicit contact's one-step compliance.

use super::implicit::ImplicitContact;
use super::modal::{ModalRail, Propagator};
use crate::vehicle::RailModel;

/// The longest coarse step in fine steps for which coefficients are kept (the tables grow as
/// its square: 16² pairs of 192 modes are about 2 MB).
pub(super) const MAX_COARSE_RATIO: usize = 16;

/// Propagators and implicit contacts for the steps (last, next) of 1..=`ratio` fine steps
/// each, except (1, 1), which is the pass's own (`BeamPass::propagator`, `implicit`).
#[derive(Debug, Clone, Default)]
pub(super) struct StepTables {
    ratio: usize,
    propagators: Vec<Propagator>,
    contacts: Vec<ImplicitContact>,
}

impl StepTables {
    /// The tables for steps of up to `ratio` fine steps `dt_s` on `rail` under `model` (wheel
    /// shapes W x K row-major; static loads for Newton's tolerance). `ratio` 1: none.
    pub(super) fn new(
        rail: &ModalRail,
        model: &RailModel,
        wheel_shapes: &[f64],
        static_loads: &[f64],
        dt_s: f64,
        ratio: usize,
    ) -> StepTables {
        let ratio = ratio.clamp(1, MAX_COARSE_RATIO);
        let mut tables = StepTables {
            ratio,
            propagators: Vec::with_capacity(ratio * ratio),
            contacts: Vec::with_capacity(ratio * ratio),
        };
        for last in 1..=ratio {
            for next in 1..=ratio {
                let (h_last, h_next) = (last as f64 * dt_s, next as f64 * dt_s);
                let propagator = if (last, next) == (1, 1) {
                    Propagator::default()
                } else if last == next {
                    Propagator::new(rail, h_next)
                } else {
                    Propagator::uneven(rail, h_last, h_next)
                };
                let contact = if (last, next) == (1, 1) {
                    ImplicitContact::default()
                } else {
                    ImplicitContact::new(
                        model,
                        wheel_shapes,
                        &propagator.b1,
                        0.5 * h_next * (h_next + h_last),
                        static_loads,
                    )
                };
                tables.propagators.push(propagator);
                tables.contacts.push(contact);
            }
        }
        tables
    }

    /// The longest step (fine steps) the tables cover.
    pub(super) fn ratio(&self) -> usize {
        self.ratio
    }

    /// The propagator and implicit contact of a step of `next` fine steps after one of
    /// `last`; `None` for (1, 1) (the pass's own). The step plan never exceeds
    /// [`StepTables::ratio`].
    pub(super) fn get(&self, last: usize, next: usize) -> Option<(&Propagator, &ImplicitContact)> {
        if (last, next) == (1, 1) {
            return None;
        }
        let index = (last - 1) * self.ratio + (next - 1);
        Some((&self.propagators[index], &self.contacts[index]))
    }
}
