//! Settlement laws: one trait ([`SettlementLaw`]), per-sleeper state ([`SleeperState`]), the
//! effective-load rule ([`EffectiveLoad::from_peak`], docs/settlement.md §1) and each law's own
//! rule for the mixed traffic of one cycle ([`SettlementLaw::advance_cycle`] over [`LoadBlock`]s).
//!
//! Laws (each documents its equation, source, units and confidence marker):
//! [`Shenton`] (Hunt eq. 5.1), [`BrLateral`] (Hunt eq. 5.3), [`Sato`] (consolidation + linear),
//! [`OreD117`] (log law in tonnage), [`Guerin`] (deflection-rate law), [`Varandas`] (load
//! histogram), [`LiSelig`] (subgrade strain). [`Law`] is the serialisable choice of one of them.
//!
//! **Units.** Everything crossing this module's boundary is SI: loads in N, deflections and
//! settlements in m, tonnage in t (the only non-SI input, because every tonnage law is written in
//! it). Each law converts to its native units (t, kN, mm, MGT) inside and says so.
//!
//! **How the loop uses it, per realisation and cycle:**
//! 1. for each sleeper, turn each axle's peak sleeper force (every axle of every vehicle type)
//!    into an [`EffectiveLoad`] with [`EffectiveLoad::from_peak`] and list it as a
//!    [`LoadBlock`] with that axle's passes in the cycle (vehicles of the type × 1);
//! 2. [`SettlementLaw::advance_cycle`] applies the whole list by the law's own mixed-traffic
//!    rule, moves the sleeper's state on and returns the settlement increment (m, downwards
//!    positive) to subtract from the sleeper's level;
//! 3. after tamping, [`SleeperState::tamp`] sets Shenton's lift and restarts consolidation.
//!
//! Mixed traffic within a cycle follows each law's source where it has a rule (Shenton: Hunt's
//! eq. 5.2 equivalent load; Varandas: the load histogram; BR lateral: Hunt's mixed-load form),
//! else pass-by-pass superposition: each load level in turn, continued by strain hardening
//! (equivalent cycles, §4), which is exact for every law whose state is additive (tonnage,
//! rate laws, pure power laws). Across cycles the nonlinear laws continue by strain hardening
//! too, a modelling choice ([M]); the alternative, time hardening (keep N, scale the
//! increment), is not implemented.
//!
//! Plain Rust over values: no I/O, no printing. Must not depend on `solver`, `profile`,
//! `vehicle` or `track`; it takes the peak forces as numbers.

mod guerin;
mod lateral;
mod li_selig;
mod load;
mod series;
mod shenton;
mod state;
mod tonnage;
mod varandas;

pub use guerin::Guerin;
pub use lateral::BrLateral;
pub use li_selig::{LiSelig, SoilClass};
pub use load::{EffectiveLoad, LoadBlock, TONNE_FORCE_N, power_mean};
pub use series::{LoadRow, SAME_SLEEPER_M, SeriesSettlement, settle_series};
pub use shenton::Shenton;
pub use state::SleeperState;
pub use tonnage::{OreD117, Sato};
pub use varandas::Varandas;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// A settlement law: how one sleeper's permanent displacement grows under a load.
///
/// `advance` and `advance_cycle` are called in the loop's innermost position (sleepers ×
/// cycles × policies), so they never allocate (except [`Varandas`], whose load history grows
/// by one entry per new load level: amortised).
pub trait SettlementLaw {
    /// Short name for messages and outputs ("shenton", "varandas", ...).
    fn name(&self) -> &'static str;

    /// Applies `cycles` axle passes of the constant `load` to `state` and returns the settlement
    /// increment in m (downwards positive, never negative). Errors (numerics) if the load or the
    /// state is not finite, so no NaN reaches an output; the caller adds which sleeper.
    fn advance(&self, state: &mut SleeperState, load: EffectiveLoad, cycles: f64) -> Result<f64>;

    /// Applies one cycle of mixed traffic, `loads` (every axle class of every vehicle type with
    /// its passes), and returns the settlement increment in m. Default: pass-by-pass
    /// superposition, each block in turn by [`Self::advance`] (strain hardening between them);
    /// a law whose source defines a mixed-traffic rule overrides it. Errors as `advance`.
    fn advance_cycle(&self, state: &mut SleeperState, loads: &[LoadBlock]) -> Result<f64> {
        let mut increment = 0.0;
        for block in loads {
            increment += self.advance(state, block.load, block.passes)?;
        }
        Ok(increment)
    }
}

/// The serialisable choice of a settlement law, tagged by `law = "..."` in a scenario, e.g.
/// `{ law = "shenton", sleeper_factor = 1.1 }`. Static dispatch: no boxing in the loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "kebab-case")]
pub enum Law {
    /// Shenton's vertical law with the lift term (`law = "shenton"`).
    Shenton(Shenton),
    /// The BR lateral law (`law = "br-lateral"`).
    BrLateral(BrLateral),
    /// Sato's vertical law (`law = "sato"`).
    Sato(Sato),
    /// The ORE D117 vertical law (`law = "ore-d117"`).
    OreD117(OreD117),
    /// Guérin's vertical law (`law = "guerin"`).
    Guerin(Guerin),
    /// Varandas' load-history law (`law = "varandas"`).
    Varandas(Varandas),
    /// Li & Selig's subgrade law (`law = "li-selig"`).
    LiSelig(LiSelig),
}

impl Law {
    /// Checks every parameter; the message names `context`, the field and its allowed range.
    pub fn validate(&self, context: &str) -> Result<()> {
        match self {
            Law::Shenton(law) => law.validate(context),
            Law::BrLateral(law) => law.validate(context),
            Law::Sato(law) => law.validate(context),
            Law::OreD117(law) => law.validate(context),
            Law::Guerin(law) => law.validate(context),
            Law::Varandas(law) => law.validate(context),
            Law::LiSelig(law) => law.validate(context),
        }
    }

    /// Which magnitude of an [`EffectiveLoad`] the law reads.
    pub fn reads(&self) -> LoadQuantity {
        match self {
            Law::Shenton(_) | Law::Sato(_) | Law::OreD117(_) => LoadQuantity::AxleLoad,
            Law::Varandas(_) | Law::LiSelig(_) => LoadQuantity::SleeperForce,
            Law::Guerin(_) => LoadQuantity::Deflection,
            Law::BrLateral(_) => LoadQuantity::LateralRatio,
        }
    }

    /// One cycle of `loads` on a sleeper's whole bed: [`SettlementLaw::advance_cycle`] on its
    /// state, and under a tamping's run-out on each undisturbed part too, the increments
    /// weighted by their shares (layers in series, [`SleeperState::taper_tamping`]). No
    /// allocation.
    pub fn advance_bed(&self, state: &mut SleeperState, loads: &[LoadBlock]) -> Result<f64> {
        let disturbed = state.disturbed_share();
        let mut increment = self.advance_cycle(state, loads)?;
        if state.beneath.is_empty() {
            return Ok(increment);
        }
        increment *= disturbed;
        for (share, part) in &mut state.beneath {
            increment += *share * self.advance_cycle(part, loads)?;
        }
        Ok(increment)
    }

    fn inner(&self) -> &dyn SettlementLaw {
        match self {
            Law::Shenton(law) => law,
            Law::BrLateral(law) => law,
            Law::Sato(law) => law,
            Law::OreD117(law) => law,
            Law::Guerin(law) => law,
            Law::Varandas(law) => law,
            Law::LiSelig(law) => law,
        }
    }
}

impl SettlementLaw for Law {
    fn name(&self) -> &'static str {
        self.inner().name()
    }

    fn advance(&self, state: &mut SleeperState, load: EffectiveLoad, cycles: f64) -> Result<f64> {
        self.inner().advance(state, load, cycles)
    }

    fn advance_cycle(&self, state: &mut SleeperState, loads: &[LoadBlock]) -> Result<f64> {
        self.inner().advance_cycle(state, loads)
    }
}

/// The magnitude of an [`EffectiveLoad`] a law reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoadQuantity {
    /// Effective axle load (Shenton, tonnage laws).
    AxleLoad,
    /// Peak sleeper force (Varandas, Li & Selig).
    SleeperForce,
    /// Elastic sleeper deflection (Guérin).
    Deflection,
    /// Lateral/vertical sleeper force ratio (BR lateral).
    LateralRatio,
}

/// Fails with a message naming `context.field`, its value and the allowed range unless `ok`.
pub(crate) fn require(
    ok: bool,
    context: &str,
    field: &str,
    value: f64,
    allowed: &str,
) -> Result<()> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(Error::input(format!(
            "{context}.{field} = {value}: must be {allowed}"
        )))
    }
}

/// Fails with a numerics error unless the load, the cycle count and the state's factor are
/// finite and usable; shared by every law so they refuse the same inputs.
fn check_inputs(law: &str, state: &SleeperState, load: &EffectiveLoad, cycles: f64) -> Result<()> {
    if !load.is_finite() {
        return Err(Error::Numerics(format!(
            "settlement law {law}: non-finite effective load {load:?}"
        )));
    }
    if !(cycles.is_finite() && cycles >= 0.0) {
        return Err(Error::Numerics(format!(
            "settlement law {law}: cycles = {cycles}, must be finite and >= 0"
        )));
    }
    let factor = state.rate_factor();
    if !(factor.is_finite() && factor > 0.0 && state.settlement_m.is_finite()) {
        return Err(Error::Numerics(format!(
            "settlement law {law}: sleeper state not usable (rate factor {factor}, settlement {} m)",
            state.settlement_m
        )));
    }
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests;
