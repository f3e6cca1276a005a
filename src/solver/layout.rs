//! The track along a pass: which vertical track lies under each position, for a route whose
//! track changes inside one pass (a bridge deck, its approach, a soft formation; issue 17).
//!
//! A [`TrackLayout`] is a sequence of pieces, each from its start to the next piece's start;
//! the first extends backwards and the last forwards without end (the run-ins carry the end
//! tracks). Equal tracks share one entry of [`TrackLayout::tracks`], and consecutive pieces of
//! the same track are one piece, so a route of identical segments is the uniform layout of its
//! track and runs the same numbers bit for bit.
//!
//! What may change between pieces is what each rail seat carries on its own: pad, sleeper mass,
//! ballast, subgrade and ballast shear (the beam solver's per-sleeper seats), the lumped track
//! under each wheel, and the sleeper grid (spacing and offset): the ground sleepers are one
//! sorted set of positions, [`SleeperGrid`], each piece's sleepers on its own track's grid.
//! A route whose tracks share one spacing and offset has the uniform grid, bit for bit.
//!
//! The rail must be the same along the pass: the beam's modal rail is one uniform beam (its
//! hinged modes are the eigenfunctions of one EI and one mass per metre; a change of rail would
//! couple every mode to every other through the step and needs another rail model, which no
//! route of one rail section calls for). A Zhai ballast mass must be present in all pieces or
//! in none (the window's ballast DOFs). Pieces breaking these rules are refused with the pieces
//! and the difference named.
//!
//! Pass statics (static state, step choice) are taken on the first piece's track, where every
//! pass of the deterioration loop starts (in the level run-in before the route); the step is
//! the smallest that any piece's track needs (the solvers check every track).

use super::grid::SleeperGrid;
use crate::error::{Error, Result};
use crate::track::Track;

/// The tracks along a pass (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct TrackLayout {
    /// Distinct tracks; entry 0 is the first piece's (the pass statics' track).
    tracks: Vec<Track>,
    /// Start of each piece (m, geometry coordinates) except the first, which has none.
    starts_m: Vec<f64>,
    /// Index into `tracks` of each piece (one more than `starts_m`).
    piece_track: Vec<usize>,
    /// The ground sleepers along the pass.
    grid: SleeperGrid,
}

/// One piece of a layout as given: where it starts (m), its track and a label for messages
/// (a segment's name or index).
#[derive(Debug, Clone)]
pub struct Piece {
    /// Start along the route (m).
    pub start_m: f64,
    /// Its track.
    pub track: Track,
    /// Label for messages.
    pub label: String,
}

impl TrackLayout {
    /// One track everywhere.
    pub fn uniform(track: Track) -> TrackLayout {
        TrackLayout {
            grid: SleeperGrid::uniform(&track),
            tracks: vec![track],
            starts_m: Vec::new(),
            piece_track: vec![0],
        }
    }

    /// A layout of `pieces` in increasing order of their starts (the first extends
    /// backwards). Refuses pieces whose rail or ballast-mass presence differ from the first's,
    /// naming both pieces and the difference.
    pub fn new(pieces: Vec<Piece>) -> Result<TrackLayout> {
        let Some(first) = pieces.first() else {
            return Err(Error::input("a track layout needs at least one piece"));
        };
        for piece in &pieces[1..] {
            check_compatible(first, piece)?;
        }
        let mut layout = TrackLayout::uniform(first.track.clone());
        for pair in pieces.windows(2) {
            if pair[1].start_m.is_nan() || pair[1].start_m <= pair[0].start_m {
                return Err(Error::input(format!(
                    "track layout: piece '{}' starts at {} m, not after piece '{}' ({} m)",
                    pair[1].label, pair[1].start_m, pair[0].label, pair[0].start_m
                )));
            }
        }
        for piece in &pieces[1..] {
            let index = match layout.tracks.iter().position(|t| *t == piece.track) {
                Some(index) => index,
                None => {
                    layout.tracks.push(piece.track.clone());
                    layout.tracks.len() - 1
                }
            };
            // A piece of the track before it continues that piece.
            if index != *layout.piece_track.last().expect("one piece at least") {
                layout.starts_m.push(piece.start_m);
                layout.piece_track.push(index);
            }
        }
        let starts = std::iter::once(f64::NEG_INFINITY).chain(layout.starts_m.iter().copied());
        let pieces: Vec<(f64, &Track)> = starts
            .zip(&layout.piece_track)
            .map(|(start, &t)| (start, &layout.tracks[t]))
            .collect();
        layout.grid = SleeperGrid::from_pieces(&pieces);
        Ok(layout)
    }

    /// The distinct tracks (entry 0 the first piece's).
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// The first piece's track: the one the pass statics are taken on.
    pub fn base(&self) -> &Track {
        &self.tracks[0]
    }

    /// True with one track everywhere.
    pub fn is_uniform(&self) -> bool {
        self.tracks.len() == 1
    }

    /// Index into [`TrackLayout::tracks`] of the track at `x_m` (a piece holds [start, next
    /// start)).
    #[inline]
    pub fn index_at(&self, x_m: f64) -> usize {
        if self.starts_m.is_empty() {
            return 0;
        }
        self.piece_track[self.starts_m.partition_point(|&s| s <= x_m)]
    }

    /// Each join between two different tracks: its position (m) and the indices into
    /// [`TrackLayout::tracks`] of the track before and after it.
    pub fn joins(&self) -> impl Iterator<Item = (f64, usize, usize)> + '_ {
        self.starts_m
            .iter()
            .zip(self.piece_track.windows(2))
            .map(|(&x, pair)| (x, pair[0], pair[1]))
    }

    /// The track at `x_m`.
    pub fn track_at(&self, x_m: f64) -> &Track {
        &self.tracks[self.index_at(x_m)]
    }

    /// The ground sleepers along the pass.
    pub fn grid(&self) -> &SleeperGrid {
        &self.grid
    }
}

/// `piece` may share a pass with `first`: the same rail, and a ballast mass in both or in
/// neither.
fn check_compatible(first: &Piece, piece: &Piece) -> Result<()> {
    let (a, b) = (&first.track, &piece.track);
    let refuse = |what: String| {
        Err(Error::input(format!(
            "segments '{}' (track '{}') and '{}' (track '{}'): {what}; a change of track inside a \
             pass may change pads, sleepers (mass, spacing), ballast and subgrade, not the rail",
            first.label,
            a.name(),
            piece.label,
            b.name()
        )))
    };
    if a.data.rail != b.data.rail {
        return refuse(format!(
            "the rail differs (EI {} vs {} N m², mass {} vs {} kg/m; the beam's modal rail is one \
             uniform beam)",
            a.data.rail.bending_stiffness_n_m2,
            b.data.rail.bending_stiffness_n_m2,
            a.data.rail.mass_kg_per_m,
            b.data.rail.mass_kg_per_m
        ));
    }
    let (ma, mb) = (a.seat.ballast_mass_kg, b.seat.ballast_mass_kg);
    if (ma > 0.0) != (mb > 0.0) {
        return refuse(format!(
            "one has a Zhai ballast mass and the other none ({ma} vs {mb} kg per rail seat)"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn piece(start_m: f64, track: &str, label: &str) -> Piece {
        Piece {
            start_m,
            track: Track::load(track).unwrap(),
            label: label.to_string(),
        }
    }

    #[test]
    fn pieces_of_one_track_are_the_uniform_layout() {
        let layout = TrackLayout::new(vec![
            piece(0.0, "hunt-standard", "a"),
            piece(40.0, "hunt-standard", "b"),
        ])
        .unwrap();
        assert_eq!(
            layout,
            TrackLayout::uniform(Track::load("hunt-standard").unwrap())
        );
    }

    #[test]
    fn the_track_at_a_position_is_its_pieces() {
        let layout = TrackLayout::new(vec![
            piece(0.0, "hunt-standard", "plain"),
            piece(40.0, "hunt-soft-pads", "deck"),
            piece(60.0, "hunt-standard", "after"),
        ])
        .unwrap();
        assert_eq!(layout.tracks().len(), 2);
        for (x, name) in [
            (-100.0, "hunt-standard"),
            (39.99, "hunt-standard"),
            (40.0, "hunt-soft-pads"),
            (59.9, "hunt-soft-pads"),
            (60.0, "hunt-standard"),
            (1e6, "hunt-standard"),
        ] {
            assert_eq!(layout.track_at(x).name(), name, "x = {x}");
        }
    }

    #[test]
    fn a_change_of_rail_or_ballast_mass_is_refused_naming_the_segments() {
        let error = TrackLayout::new(vec![
            piece(0.0, "hunt-standard", "plain"),
            piece(40.0, "xiao-ballasted", "deck"),
        ])
        .unwrap_err()
        .to_string();
        assert!(
            error.contains("'plain'") && error.contains("'deck'") && error.contains("rail"),
            "{error}"
        );
        // A change of sleeper spacing is taken: the grid is no longer uniform.
        let mut spaced = Track::load("hunt-standard").unwrap();
        spaced.data.sleepers.spacing_m = 0.6;
        let layout = TrackLayout::new(vec![
            piece(0.0, "hunt-standard", "plain"),
            Piece {
                start_m: 40.0,
                track: spaced,
                label: "close".into(),
            },
        ])
        .unwrap();
        assert!(!layout.grid().is_uniform());
        let grid = layout.grid();
        assert_eq!(grid.spacing_m(grid.ceil_index(41.0)), 0.6);
        assert_eq!(grid.spacing_m(grid.floor_index(39.0)), 0.7);
        let mut zhai = Track::load("xiao-ballasted").unwrap();
        zhai.seat.ballast_mass_kg = 0.0;
        let error = TrackLayout::new(vec![
            piece(0.0, "xiao-ballasted", "a"),
            Piece {
                start_m: 40.0,
                track: zhai,
                label: "b".into(),
            },
        ])
        .unwrap_err()
        .to_string();
        assert!(error.contains("Zhai ballast mass"), "{error}");
    }

    /// Hunt's standard track with its ballast `factor` times stiffer (a bridge deck's stiff
    /// support, say).
    fn stiffer(factor: f64) -> Track {
        let mut data = Track::load("hunt-standard").unwrap().data;
        data.name = format!("hunt-standard, ballast x{factor}");
        data.ballast.stiffness_n_per_m2 = data.ballast.stiffness_n_per_m2.map(|k| k * factor);
        Track::from_data(data, "test track").unwrap()
    }

    /// The largest ballast force per rail seat (N) over the sleepers of `pass` in [from, to).
    fn peak_between(pass: &crate::solver::PassResult, from: f64, to: f64) -> f64 {
        let s = &pass.sleepers;
        (0..s.x_m.len())
            .filter(|&i| (from..to).contains(&s.x_m[i]))
            .map(|i| s.max_over_axles(&s.peak_ballast_n, i))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    #[test]
    fn a_stiff_to_soft_transition_raises_the_peak_ballast_force_on_its_soft_side() {
        // A level track, stiff (ballast x4, a bridge deck) before 50 m and Hunt's standard
        // (the embankment) after, against each track alone. Before the step the deck carries
        // what it carries alone. At the step the last deck sleeper takes the load the softer
        // side cannot (the two-foundation statics of the `beam` tests) and the first soft
        // sleeper is held up by the deck; the wheels then drop onto the softer support, and
        // the vehicle's response raises the soft side's peak ballast force above the
        // embankment alone's (the bridge approach of Dahlberg 2010 and Varandas et al. 2011):
        // +5 to 6 % in the beam at 80 and 160 km/h from the stiffness step alone (that
        // literature's large forces come with the settlement the soft side then develops).
        // The lumped track, blended across the join (`JoinShare`), gives +5.0 % at 160 km/h
        // (its spring changed at once: +23 %).
        use crate::profile::Geometry;
        use crate::solver::{Integrator, Options, PassResult, Solver, SolverKind};
        use crate::vehicle::Vehicle;
        let step = 50.0;
        let (deck, embankment) = (stiffer(4.0), Track::load("hunt-standard").unwrap());
        let layout = TrackLayout::new(vec![
            Piece {
                start_m: 0.0,
                track: deck.clone(),
                label: "deck".into(),
            },
            Piece {
                start_m: step,
                track: embankment.clone(),
                label: "embankment".into(),
            },
        ])
        .unwrap();
        let geometry = Geometry::flat(110.0, 0.1, &[]);
        let vehicle = Vehicle::load("hunt-freight-25t").unwrap();
        let spacing = embankment.spacing_m();
        for (speed_kmh, kind, integrator) in [
            (80.0, SolverKind::Beam, Integrator::Fast),
            (160.0, SolverKind::Beam, Integrator::Fast),
            (160.0, SolverKind::Beam, Integrator::Reference),
            (160.0, SolverKind::Lumped, Integrator::Fast),
        ] {
            {
                let options = Options {
                    integrator,
                    ..Options::default()
                };
                let run = |layout: TrackLayout| -> PassResult {
                    Solver::on_layout(kind, layout, options.clone())
                        .pass(&geometry, &vehicle, speed_kmh / 3.6)
                        .unwrap()
                };
                let pass = run(layout.clone());
                let only_deck = run(TrackLayout::uniform(deck.clone()));
                let only_embankment = run(TrackLayout::uniform(embankment.clone()));
                let soft_side = (step, step + 20.0);
                let deck_side = (step - 30.0, step - 10.0);
                let peak = |pass: &PassResult, (from, to): (f64, f64)| peak_between(pass, from, to);
                let soft = peak(&pass, soft_side);
                let soft_alone = peak(&only_embankment, soft_side);
                let stiff = peak(&pass, deck_side);
                let last_stiff = peak(&pass, (step - spacing, step));
                let first_soft = peak(&pass, (step, step + spacing));
                eprintln!(
                    "{speed_kmh} km/h {kind:?} {integrator:?}: peak ballast force per rail seat \
                     over 20 m past the step {:.2} kN vs {:.2} kN without the deck \
                     (+{:.1} %); deck {:.2} kN ({:.2} kN alone), last deck sleeper {:.2} kN, \
                     first soft sleeper {:.2} kN",
                    1e-3 * soft,
                    1e-3 * soft_alone,
                    100.0 * (soft / soft_alone - 1.0),
                    1e-3 * stiff,
                    1e-3 * peak(&only_deck, deck_side),
                    1e-3 * last_stiff,
                    1e-3 * first_soft
                );
                let case = format!("{speed_kmh} km/h {kind:?} {integrator:?}");
                // Before the step the deck is the deck alone (the vehicle has not reached it).
                assert!(
                    (stiff / peak(&only_deck, deck_side) - 1.0).abs() < 0.005,
                    "{case}"
                );
                assert!(soft > 1.03 * soft_alone, "{case}");
                if kind == SolverKind::Beam {
                    assert!(last_stiff > 1.05 * stiff, "{case}");
                    assert!(first_soft < 0.95 * peak(&only_embankment, (step, step + spacing)));
                }
            }
        }
    }

    #[test]
    fn the_lumped_track_meets_a_stiff_deck_without_the_kick_of_an_instant_change() {
        // A level track, Hunt's standard (the embankment) before 50 m and a deck of ballast x4
        // after: the soft-to-stiff entry of a bridge. A lumped spring that changed at once
        // under the wheel would meet it with the deck's stiffness at the embankment's
        // deflection; blended across the join as the point stiffness of Hetényi's beam on the
        // two foundations, the wheel force excursion stays below twice the beam's (10 kN
        // against 23 kN at 160 km/h) and the deck's peak ballast force past the join is the
        // deck's within 8 % (4.9 %; the beam's 3.1 %). The instant change gave an excursion
        // of 281 kN and +17 %.
        use crate::profile::Geometry;
        use crate::solver::{Options, PassResult, Solver, SolverKind};
        use crate::vehicle::Vehicle;
        let join = 50.0;
        let (embankment, deck) = (Track::load("hunt-standard").unwrap(), stiffer(4.0));
        let layout = TrackLayout::new(vec![
            piece(0.0, "hunt-standard", "embankment"),
            Piece {
                start_m: join,
                track: deck.clone(),
                label: "deck".into(),
            },
        ])
        .unwrap();
        let geometry = Geometry::flat(110.0, 0.1, &[]);
        let vehicle = Vehicle::load("hunt-freight-25t").unwrap();
        let speed_m_s = 160.0 / 3.6;
        let run = |kind: SolverKind, layout: TrackLayout| -> PassResult {
            Solver::on_layout(kind, layout, Options::default())
                .pass(&geometry, &vehicle, speed_m_s)
                .unwrap()
        };
        let excursion = |pass: &PassResult, alone: &PassResult| {
            let peak = |p: &PassResult| {
                p.summary
                    .peak_wheel_force_n
                    .iter()
                    .cloned()
                    .fold(0.0, f64::max)
            };
            let low = |p: &PassResult| {
                p.summary
                    .min_wheel_force_n
                    .iter()
                    .cloned()
                    .fold(f64::INFINITY, f64::min)
            };
            (peak(pass) - peak(alone)).max(low(alone) - low(pass))
        };
        let mut found = Vec::new();
        for kind in [SolverKind::Beam, SolverKind::Lumped] {
            let pass = run(kind, layout.clone());
            let alone = run(kind, TrackLayout::uniform(embankment.clone()));
            let deck_alone = run(kind, TrackLayout::uniform(deck.clone()));
            let past = (join + 2.0, join + 12.0);
            let on_deck = peak_between(&pass, past.0, past.1);
            let deck_only = peak_between(&deck_alone, past.0, past.1);
            let kick = excursion(&pass, &alone);
            eprintln!(
                "{kind:?}: wheel force excursion at the join {:.2} kN; deck peak ballast force \
                 2-12 m past it {:.2} kN ({:.2} kN on the deck alone)",
                1e-3 * kick,
                1e-3 * on_deck,
                1e-3 * deck_only
            );
            found.push((kick, on_deck / deck_only));
        }
        let (beam, lumped) = (found[0], found[1]);
        assert!(
            lumped.0 < 2.0 * beam.0.max(2e3),
            "lumped {lumped:?} beam {beam:?}"
        );
        assert!(
            (lumped.1 - 1.0).abs() < 0.08,
            "lumped {lumped:?} beam {beam:?}"
        );
    }

    /// Hunt's standard track with its sleepers at `spacing_m` (the same rail seats: closer
    /// sleepers carry more per metre).
    fn spaced(spacing_m: f64) -> Track {
        let standard = Track::load("hunt-standard").unwrap();
        let mut data = standard.data.clone();
        data.name = format!("hunt-standard, sleepers at {spacing_m} m");
        data.sleepers.spacing_m = spacing_m;
        let mut track = Track::from_data(data, "test track").unwrap();
        track.seat = standard.seat;
        track
    }

    #[test]
    fn a_pass_across_a_change_of_sleeper_spacing_meets_each_spacing_alone() {
        // A level track with sleepers at 0.7 m before 50 m and 0.6 m after (the same seats),
        // against each spacing alone: away from the change the per-sleeper peak ballast force
        // is that spacing's alone (the closer sleepers share the wheel among more seats), and
        // the change itself (beam) adds less than a third to the wheel force excursion of the
        // sleeper passing and start of either alone, under 6 % of the static wheel force. The
        // fast integrator (FFT where the window lies on one grid, the shape table across the
        // change) matches the reference per sleeper to 1 %.
        use crate::profile::Geometry;
        use crate::solver::{Integrator, Options, PassResult, Solver, SolverKind};
        use crate::vehicle::Vehicle;
        let change = 50.0;
        let (wide, close) = (Track::load("hunt-standard").unwrap(), spaced(0.6));
        let layout = TrackLayout::new(vec![
            Piece {
                start_m: 0.0,
                track: wide.clone(),
                label: "wide".into(),
            },
            Piece {
                start_m: change,
                track: close.clone(),
                label: "close".into(),
            },
        ])
        .unwrap();
        assert!(!layout.grid().is_uniform());
        let geometry = Geometry::flat(110.0, 0.1, &[]);
        let vehicle = Vehicle::load("hunt-freight-25t").unwrap();
        let speed_kmh = 100.0;
        let mut reference_pass = None;
        for (kind, integrator) in [
            (SolverKind::Beam, Integrator::Reference),
            (SolverKind::Beam, Integrator::Fast),
            (SolverKind::Lumped, Integrator::Fast),
        ] {
            let options = Options {
                integrator,
                ..Options::default()
            };
            let run = |layout: TrackLayout| -> PassResult {
                Solver::on_layout(kind, layout, options.clone())
                    .pass(&geometry, &vehicle, speed_kmh / 3.6)
                    .unwrap()
            };
            let pass = run(layout.clone());
            let only_wide = run(TrackLayout::uniform(wide.clone()));
            let only_close = run(TrackLayout::uniform(close.clone()));
            let case = format!("{kind:?} {integrator:?}");
            // Sleepers on each piece's grid.
            let s = &pass.sleepers;
            for (i, &x) in s.x_m.iter().enumerate() {
                let spacing = if x < change { 0.7 } else { 0.6 };
                let j = x / spacing;
                assert!((j - j.round()).abs() < 1e-9, "{case}: sleeper {i} at {x}");
            }
            let peak = |pass: &PassResult, from: f64, to: f64| peak_between(pass, from, to);
            let (wide_side, close_side) = ((20.0, 40.0), (60.0, 80.0));
            let on_wide = peak(&pass, wide_side.0, wide_side.1);
            let on_close = peak(&pass, close_side.0, close_side.1);
            let wide_alone = peak(&only_wide, wide_side.0, wide_side.1);
            let close_alone = peak(&only_close, close_side.0, close_side.1);
            let static_n = pass.summary.static_wheel_force_n[0];
            let excitation = |pass: &PassResult| {
                let w = &pass.summary;
                (0..w.peak_wheel_force_n.len())
                    .map(|j| {
                        (w.peak_wheel_force_n[j] - w.static_wheel_force_n[j])
                            .max(w.static_wheel_force_n[j] - w.min_wheel_force_n[j])
                    })
                    .fold(0.0, f64::max)
            };
            eprintln!(
                "{case}: peak ballast force per rail seat on 0.7 m {:.2} kN ({:.2} alone), on \
                 0.6 m {:.2} kN ({:.2} alone); largest wheel force excursion {:.2} kN (alone \
                 {:.2} and {:.2}), static {:.1} kN",
                1e-3 * on_wide,
                1e-3 * wide_alone,
                1e-3 * on_close,
                1e-3 * close_alone,
                1e-3 * excitation(&pass),
                1e-3 * excitation(&only_wide),
                1e-3 * excitation(&only_close),
                1e-3 * static_n
            );
            assert!(
                (on_wide / wide_alone - 1.0).abs() < 0.005,
                "{case} wide side"
            );
            assert!(
                close_alone < 0.95 * wide_alone,
                "{case}: closer sleepers share the load"
            );
            if kind == SolverKind::Lumped {
                // Hunt's lumped spring under a wheel jumps at the change (the exaggeration of
                // the stiffness-step test): the ring-down still shows 10 m on.
                assert!(
                    (on_close / close_alone - 1.0).abs() < 0.02,
                    "{case} close side"
                );
                continue;
            }
            assert!(
                (on_close / close_alone - 1.0).abs() < 0.01,
                "{case} close side"
            );
            let alone = excitation(&only_wide).max(excitation(&only_close));
            assert!(
                excitation(&pass) < 1.3 * alone && excitation(&pass) < 0.06 * static_n,
                "{case}: the change is smooth"
            );
            {
                match reference_pass.take() {
                    None => reference_pass = Some(pass),
                    Some(reference) => {
                        let (a, b): (&PassResult, &PassResult) = (&reference, &pass);
                        assert_eq!(a.sleepers.x_m, b.sleepers.x_m);
                        for i in 0..a.sleepers.x_m.len() {
                            let (p, q) = (
                                a.sleepers.max_over_axles(&a.sleepers.peak_ballast_n, i),
                                b.sleepers.max_over_axles(&b.sleepers.peak_ballast_n, i),
                            );
                            assert!(
                                (p - q).abs() < 0.01 * p.abs().max(1e3),
                                "fast vs reference at {} m: {p} vs {q}",
                                a.sleepers.x_m[i]
                            );
                        }
                    }
                }
            }
        }
    }
}
