//! Per-sleeper state: what a law needs to continue from one cycle to the next.

/// The state of one sleeper (or one sleeper's lateral position, for [`super::BrLateral`]).
///
/// `settlement_m` is the law's own variable: settlement accumulated **since the last tamping**
/// (strain-hardening laws continue from it). The sleeper's absolute level belongs to the loop.
#[derive(Debug, Clone, PartialEq)]
pub struct SleeperState {
    /// Settlement since the last tamping or renewal, m, downwards positive.
    pub settlement_m: f64,
    /// Axle passes since the last tamping (informative; no law continues from it).
    pub cycles: f64,
    /// Effective tonnage since the last tamping, t (effective axle load in t × passes); the
    /// state variable of the tonnage laws ([`super::Sato`], [`super::OreD117`]).
    pub tonnage_t: f64,
    /// Lift at the last tamping, mm (Shenton's L term; 0 for new or renewed track).
    pub lift_mm: f64,
    /// Ballast variability: a per-sleeper multiplier on every law's settlement, drawn by the
    /// loop (lognormal, spatially correlated). 1 = nominal.
    pub variability_factor: f64,
    /// Deterioration-rate multiplier raised by maintenance after each tamping (1 = new track).
    pub deterioration_factor: f64,
    /// Tampings since the last renewal.
    pub tampings: u32,
    /// Varandas load history: (load / F_0, passes) sorted by load, equal loads merged.
    pub(crate) history: Vec<(f64, f64)>,
    /// Under a tamping's run-out, the parts of the bed the work left undisturbed: (share of
    /// the settlement, that part's state); empty for a bed tamped as a whole
    /// ([`SleeperState::taper_tamping`]).
    pub(crate) beneath: Vec<(f64, SleeperState)>,
}

impl Default for SleeperState {
    fn default() -> Self {
        SleeperState::new(1.0)
    }
}

impl SleeperState {
    /// A new (or renewed) sleeper with the given ballast variability factor.
    pub fn new(variability_factor: f64) -> Self {
        SleeperState {
            settlement_m: 0.0,
            cycles: 0.0,
            tonnage_t: 0.0,
            lift_mm: 0.0,
            variability_factor,
            deterioration_factor: 1.0,
            tampings: 0,
            history: Vec::new(),
            beneath: Vec::new(),
        }
    }

    /// The multiplier every law applies to its settlement: variability × deterioration.
    pub fn rate_factor(&self) -> f64 {
        self.variability_factor * self.deterioration_factor
    }

    /// Tamping (docs/settlement.md §4, §10): sets Shenton's lift `lift_mm`, the lift of the
    /// tamped length (the maintenance loop passes the section's mean lift; negative lifts are
    /// clamped to 0: a tamper only raises), restarts consolidation (N = 0, settlement and
    /// tonnage since tamping = 0, Varandas history cleared: the ballast is rearranged),
    /// multiplies the deterioration factor by `rate_growth` (>= 1) and counts the tamping.
    pub fn tamp(&mut self, lift_mm: f64, rate_growth: f64) {
        self.restart_consolidation();
        self.lift_mm = lift_mm.max(0.0);
        self.deterioration_factor *= rate_growth;
        self.tampings += 1;
    }

    /// A sleeper in the run-out of a tamping, where the tamper's lift and squeeze taper to
    /// nothing at the untouched track (docs/settlement.md §10, [M]): `self` holds the state the
    /// full tamping gave it, `before` the state it had, and `share` in [0, 1] is the part of
    /// the bed the work disturbed (1 at the run-out's inner end, 0 at the untouched
    /// neighbour). The bed settles as layers in series: the disturbed share consolidates
    /// afresh from `self`, the rest continues from `before` (its own parts kept), so the
    /// consolidation a tamping restarts tapers out with the work instead of ending in a step.
    /// `share` = 1 is the full tamping, 0 leaves `before`'s settlement.
    pub fn taper_tamping(&mut self, before: &SleeperState, share: f64) {
        let keep = 1.0 - share.clamp(0.0, 1.0);
        let mut undisturbed = before.clone();
        let parts = std::mem::take(&mut undisturbed.beneath);
        let fresh_before = 1.0 - parts.iter().map(|(w, _)| w).sum::<f64>();
        self.beneath = std::iter::once((fresh_before, undisturbed))
            .chain(parts)
            .map(|(w, part)| (keep * w, part))
            // A part that carries less than 0.1 % of the settlement counts as disturbed.
            .filter(|(w, _)| *w >= 1e-3)
            .collect();
    }

    /// The share of the sleeper's settlement its disturbed (last tamped) bed carries: 1 unless
    /// it lies in a tamping's run-out ([`SleeperState::taper_tamping`]).
    pub fn disturbed_share(&self) -> f64 {
        1.0 - self.beneath.iter().map(|(w, _)| w).sum::<f64>()
    }

    /// Renewal: new ballast, as new track (L = 0, factor 1, no tampings), same variability.
    pub fn renew(&mut self) {
        self.restart_consolidation();
        self.lift_mm = 0.0;
        self.deterioration_factor = 1.0;
        self.tampings = 0;
    }

    /// Number of distinct load levels in the Varandas history.
    pub fn history_len(&self) -> usize {
        self.history.len()
    }

    fn restart_consolidation(&mut self) {
        self.beneath.clear();
        self.settlement_m = 0.0;
        self.cycles = 0.0;
        self.tonnage_t = 0.0;
        self.history.clear();
    }
}
