//! The per-rail vehicle model: half of every mass, inertia, spring, damper and friction level
//! of the whole vehicle on one rail (Hunt 1986 §3.1 with the per-rail rule of
//! `docs/track-models.md` §6), so that a contact force is the force of one wheel on
//! one rail and the track parameters (per rail) are used as printed.
//!
//! Coordinates are Hunt's track-following ones (§3.2, eq 3.2): every DOF is measured relative to
//! the position it would have if the vehicle followed the (down-positive) irregularity z_t = -r
//! exactly. `track_map` gives that position as a combination of the irregularity under each
//! wheel; the profile then enters only as the forcing -M Z̈_t and every suspension deflection is
//! the same in relative and absolute coordinates.
//!
//! Sign convention: displacements down positive; an element's deflection x = sum(c_i z_i) is
//! positive in compression and its force P (compression positive) acts as -c_i P on DOF i.

use super::{GRAVITY_M_PER_S2, Kind, SuspensionData, Vehicle};

/// What a degree of freedom is (used to name modes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DofKind {
    /// Car body vertical displacement.
    BodyBounce,
    /// Car body pitch.
    BodyPitch,
    /// Bogie frame vertical displacement.
    BogieBounce,
    /// Bogie frame pitch.
    BogiePitch,
    /// Wheelset vertical displacement.
    Wheelset,
}

/// One degree of freedom of the per-rail model.
#[derive(Debug, Clone, PartialEq)]
pub struct Dof {
    /// What it is.
    pub kind: DofKind,
    /// Mass (kg) or pitch inertia (kg m²), per rail.
    pub inertia: f64,
    /// Constant force (N): gravity on bounce DOFs plus, for the wheelset-only vehicle, the
    /// static share of the isolated sprung load.
    pub constant_force_n: f64,
}

/// Viscous damper with optional series stiffness (Hunt Fig 3.4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Viscous {
    /// Damping coefficient (N s/m).
    pub damping_n_s_per_m: f64,
    /// Series stiffness (N/m); infinite for a rigid connection.
    pub series_stiffness_n_per_m: f64,
}

/// Elastic-plastic friction damper: Coulomb slider of limit `limit_n` in series with a stiff
/// spring (Hunt Fig 3.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    /// Coulomb limit of the slider (N).
    pub limit_n: f64,
    /// The stiff spring in series with it (N/m).
    pub series_stiffness_n_per_m: f64,
}

/// One suspension element: a linear spring with, in parallel, an optional viscous damper (with
/// series stiffness) and an optional friction damper (Hunt §3.3, element types 1 and 2).
#[derive(Debug, Clone, PartialEq)]
pub struct Suspension {
    /// (DOF index, coefficient) pairs: x = sum(c z).
    pub coupling: Vec<(usize, f64)>,
    /// The linear spring (N/m).
    pub stiffness_n_per_m: f64,
    /// The viscous damper in parallel, if any.
    pub viscous: Option<Viscous>,
    /// The friction damper in parallel, if any.
    pub friction: Option<Friction>,
}

/// A wheel (one wheel of a wheelset, on the modelled rail).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wheel {
    /// Index of the wheelset DOF.
    pub dof: usize,
    /// Distance behind the front axle (m).
    pub offset_m: f64,
}

/// The assembled per-rail vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct RailModel {
    /// The vehicle's name.
    pub name: String,
    /// Degrees of freedom, body first.
    pub dofs: Vec<Dof>,
    /// Suspension elements.
    pub elements: Vec<Suspension>,
    /// Wheels from the front.
    pub wheels: Vec<Wheel>,
    /// Track-following map, row-major dofs x wheels: Z_t[i] = sum_j map[i][j] z_t(wheel j).
    pub track_map: Vec<f64>,
    /// Hertz constant G (m N^-2/3) of every wheel.
    pub hertz_coefficient_m_per_n_2_3: f64,
}

impl RailModel {
    /// Assembles the per-rail model of `vehicle`.
    pub fn new(vehicle: &Vehicle) -> RailModel {
        let mut model = RailModel {
            name: vehicle.name.clone(),
            dofs: Vec::new(),
            elements: Vec::new(),
            wheels: Vec::new(),
            track_map: Vec::new(),
            hertz_coefficient_m_per_n_2_3: vehicle.hertz_coefficient_m_per_n_2_3,
        };
        let half = 0.5;
        let wheelset_mass = half * vehicle.wheelset_mass_kg;
        let mut map_rows: Vec<Vec<f64>> = Vec::new();
        match vehicle.kind {
            Kind::Bogie => {
                let a = vehicle.semi_axle_spacing_m.unwrap_or(0.0);
                let b = vehicle.semi_bogie_spacing_m.unwrap_or(0.0);
                let body = model.bounce(
                    DofKind::BodyBounce,
                    half * vehicle.body_mass_kg.unwrap_or(0.0),
                );
                let body_pitch = model.pitch(
                    DofKind::BodyPitch,
                    half * vehicle.body_pitch_inertia_kg_m2.unwrap_or(0.0),
                );
                map_rows.push(vec![0.25; 4]);
                map_rows.push(vec![0.25 / b, 0.25 / b, -0.25 / b, -0.25 / b]);
                let mut frames = Vec::new();
                for (bogie, sign) in [(0usize, 1.0), (1, -1.0)] {
                    let frame = model.bounce(
                        DofKind::BogieBounce,
                        half * vehicle.bogie_mass_kg.unwrap_or(0.0),
                    );
                    let frame_pitch = model.pitch(
                        DofKind::BogiePitch,
                        half * vehicle.bogie_pitch_inertia_kg_m2.unwrap_or(0.0),
                    );
                    let mut bounce_row = vec![0.0; 4];
                    let mut pitch_row = vec![0.0; 4];
                    bounce_row[2 * bogie] = 0.5;
                    bounce_row[2 * bogie + 1] = 0.5;
                    pitch_row[2 * bogie] = 0.5 / a;
                    pitch_row[2 * bogie + 1] = -0.5 / a;
                    map_rows.push(bounce_row);
                    map_rows.push(pitch_row);
                    // Secondary: body at the pivot (z_b +- b phi_b) over the frame.
                    model.suspension(
                        vec![(body, 1.0), (body_pitch, sign * b), (frame, -1.0)],
                        vehicle.secondary.as_ref(),
                    );
                    frames.push((frame, frame_pitch));
                }
                for (bogie, (frame, frame_pitch)) in frames.into_iter().enumerate() {
                    for (axle, sign) in [(0usize, 1.0), (1, -1.0)] {
                        let index = 2 * bogie + axle;
                        let wheel = model.bounce(DofKind::Wheelset, wheelset_mass);
                        let mut row = vec![0.0; 4];
                        row[index] = 1.0;
                        map_rows.push(row);
                        model.suspension(
                            vec![(frame, 1.0), (frame_pitch, sign * a), (wheel, -1.0)],
                            vehicle.primary.as_ref(),
                        );
                        let offset = 2.0 * b * bogie as f64 + 2.0 * a * axle as f64;
                        model.wheels.push(Wheel {
                            dof: wheel,
                            offset_m: offset,
                        });
                    }
                }
            }
            Kind::TwoAxle => {
                let a = vehicle.semi_axle_spacing_m.unwrap_or(0.0);
                let body = model.bounce(
                    DofKind::BodyBounce,
                    half * vehicle.body_mass_kg.unwrap_or(0.0),
                );
                let body_pitch = model.pitch(
                    DofKind::BodyPitch,
                    half * vehicle.body_pitch_inertia_kg_m2.unwrap_or(0.0),
                );
                map_rows.push(vec![0.5, 0.5]);
                map_rows.push(vec![0.5 / a, -0.5 / a]);
                for (axle, sign) in [(0usize, 1.0), (1, -1.0)] {
                    let wheel = model.bounce(DofKind::Wheelset, wheelset_mass);
                    let mut row = vec![0.0; 2];
                    row[axle] = 1.0;
                    map_rows.push(row);
                    model.suspension(
                        vec![(body, 1.0), (body_pitch, sign * a), (wheel, -1.0)],
                        vehicle.primary.as_ref(),
                    );
                    model.wheels.push(Wheel {
                        dof: wheel,
                        offset_m: 2.0 * a * axle as f64,
                    });
                }
            }
            Kind::Wheelsets => {
                let positions = vehicle.axle_positions_m.clone().unwrap_or_default();
                let wheel_load = half * vehicle.axle_load_kg.unwrap_or(0.0) * GRAVITY_M_PER_S2;
                for (axle, offset) in positions.iter().enumerate() {
                    let wheel = model.bounce(DofKind::Wheelset, wheelset_mass);
                    // Gravity on the wheelset plus the isolated sprung share as a constant force.
                    model.dofs[wheel].constant_force_n = wheel_load;
                    let mut row = vec![0.0; positions.len()];
                    row[axle] = 1.0;
                    map_rows.push(row);
                    model.wheels.push(Wheel {
                        dof: wheel,
                        offset_m: *offset,
                    });
                }
            }
        }
        model.track_map = map_rows.concat();
        model
    }

    fn bounce(&mut self, kind: DofKind, mass_kg: f64) -> usize {
        self.dofs.push(Dof {
            kind,
            inertia: mass_kg,
            constant_force_n: mass_kg * GRAVITY_M_PER_S2,
        });
        self.dofs.len() - 1
    }

    fn pitch(&mut self, kind: DofKind, inertia_kg_m2: f64) -> usize {
        self.dofs.push(Dof {
            kind,
            inertia: inertia_kg_m2,
            constant_force_n: 0.0,
        });
        self.dofs.len() - 1
    }

    /// Adds a suspension element with the per-rail half of the file's values.
    fn suspension(&mut self, coupling: Vec<(usize, f64)>, data: Option<&SuspensionData>) {
        let Some(data) = data else { return };
        let half = 0.5;
        let viscous = (data.damping_n_s_per_m > 0.0).then_some(Viscous {
            damping_n_s_per_m: half * data.damping_n_s_per_m,
            series_stiffness_n_per_m: if data.damper_series_stiffness_n_per_m > 0.0 {
                half * data.damper_series_stiffness_n_per_m
            } else {
                f64::INFINITY
            },
        });
        let friction = (data.friction_force_n > 0.0).then_some(Friction {
            limit_n: half * data.friction_force_n,
            series_stiffness_n_per_m: half * data.friction_series_stiffness_n_per_m,
        });
        self.elements.push(Suspension {
            coupling,
            stiffness_n_per_m: half * data.stiffness_n_per_m,
            viscous,
            friction,
        });
    }

    /// Number of DOFs.
    pub fn len(&self) -> usize {
        self.dofs.len()
    }

    /// True for a model without DOFs (never built from a valid file).
    pub fn is_empty(&self) -> bool {
        self.dofs.is_empty()
    }

    /// Track-following coefficient of DOF `dof` on wheel `wheel`.
    pub fn track_coefficient(&self, dof: usize, wheel: usize) -> f64 {
        self.track_map[dof * self.wheels.len() + wheel]
    }

    /// Distance from the front to the rear axle (m).
    pub fn length_m(&self) -> f64 {
        self.wheels.iter().map(|w| w.offset_m).fold(0.0, f64::max)
    }

    /// Linear stiffness matrix of the suspension (row-major n x n). `friction_locked` adds each
    /// friction element's series stiffness (the locked state of Hunt §3.3).
    pub fn stiffness_matrix(&self, friction_locked: bool) -> Vec<f64> {
        let n = self.len();
        let mut matrix = vec![0.0; n * n];
        for element in &self.elements {
            let mut k = element.stiffness_n_per_m;
            if friction_locked && let Some(friction) = element.friction {
                k += friction.series_stiffness_n_per_m;
            }
            add_outer(&mut matrix, n, &element.coupling, k);
        }
        matrix
    }

    /// Linear viscous damping matrix (dampers with series stiffness taken as rigid).
    pub fn damping_matrix(&self) -> Vec<f64> {
        let n = self.len();
        let mut matrix = vec![0.0; n * n];
        for element in &self.elements {
            if let Some(viscous) = element.viscous {
                add_outer(&mut matrix, n, &element.coupling, viscous.damping_n_s_per_m);
            }
        }
        matrix
    }

    /// Static contact force of each wheel (N) on rigid supports, from the spring stiffness alone
    /// (dampers and friction carry nothing at rest): solve K_ff z_f = f_f for the non-wheel
    /// DOFs, then the wheel reaction is f_w - K_wf z_f.
    pub fn static_wheel_loads_n(&self) -> Vec<f64> {
        let n = self.len();
        let stiffness = self.stiffness_matrix(false);
        let wheel_dofs: Vec<usize> = self.wheels.iter().map(|w| w.dof).collect();
        let free: Vec<usize> = (0..n).filter(|i| !wheel_dofs.contains(i)).collect();
        let mut displacement = vec![0.0; n];
        if !free.is_empty() {
            let k = nalgebra::DMatrix::from_fn(free.len(), free.len(), |r, c| {
                stiffness[free[r] * n + free[c]]
            });
            let f =
                nalgebra::DVector::from_fn(free.len(), |r, _| self.dofs[free[r]].constant_force_n);
            let solution = k
                .lu()
                .solve(&f)
                .unwrap_or_else(|| nalgebra::DVector::zeros(free.len()));
            for (r, &i) in free.iter().enumerate() {
                displacement[i] = solution[r];
            }
        }
        wheel_dofs
            .iter()
            .map(|&w| {
                let coupled: f64 = (0..n).map(|j| stiffness[w * n + j] * displacement[j]).sum();
                self.dofs[w].constant_force_n - coupled
            })
            .collect()
    }
}

/// matrix += k c c^T for a sparse coupling c.
pub fn add_outer(matrix: &mut [f64], n: usize, coupling: &[(usize, f64)], k: f64) {
    for &(i, ci) in coupling {
        for &(j, cj) in coupling {
            matrix[i * n + j] += k * ci * cj;
        }
    }
}
