//! The sustained-slamming integrator: free flight, contacts, located events, peaks.
//!
//! ## Units and state
//! Dimensionless as model.md §3 with the top plate's effective mass `m_e`: time `τ = ω·t`
//! (`ω = sqrt(k_g/m_e)`), lateral lengths in `sqrt(I/A)`, forces in `k_g·sqrt(I/A)`, energies
//! in `k_g·(I/A)`. The state is the lateral position `Y_j` and velocity of each plate (one for
//! `corner`, top and bottom for `rigid_skip`); for the rigid skip `(Y_top, Y_bot)` is a linear
//! change of the coordinates `(d, θ)`, `Y_j = d + θ·a_j`. Newton's laws in these coordinates
//! are `Y_j'' = Σ_k G_jk·F_k` with the mobility `G_jk = m_e·(1/m + a_j·a_k/I_G)`: `G_top,top = 1`,
//! so the top plate alone obeys `Y'' = −T̄` exactly (thesis eq. 2.6), whatever the model.
//!
//! ## Faces and forces
//! Each plate has a face towards A (`δ_A = Y − C_A − E_A(ξ)`) and one towards B
//! (`δ_B = −Y − C_B + E_B(ξ)`), positive = penetration. An active face pushes its plate away
//! from its guide with `F̄ = T̄(δ, ξ_f) + 2ζ·δ'` — the single-event [`ForceLaw`] at the plate's
//! fractional position in its span, plus the dashpot (`c_d = 2ζ·sqrt(k_g·m_e)` is `2ζ` in
//! these units). Inside a step the set of active faces is fixed and the law is used through
//! its odd analytic continuation (as the single-event integrator does), so the right-hand side
//! is smooth and the contact's end is located on the step's interpolant as the root of `δ`
//! (ζ = 0) or of `F̄` (ζ > 0: the plate leaves when the force would pull).
//!
//! ## Integration
//! In free flight the motion is exact (straight lines), and since each guide face is straight
//! between bunton levels every penetration is piecewise linear in time: the next contact start
//! is found exactly, piece by piece. In undamped contacts on a Fourier guide the plates are
//! stepped by their Taylor series in time (`sustained::taylor`, the force law's series from
//! `engine::force_series`): each step's length is the one its last terms allow at the
//! tolerance, and its polynomial is kept with the segment, which every later reading of the
//! step (events, maxima, histories) evaluates. Elsewhere — the exact guide, whose closed form
//! has no series here, and contacts with a dashpot, whose force depends on the velocity — the
//! state is stepped with error control by the single-event engine's Runge–Kutta–Nyström pair
//! RKN6(4)6FM (undamped) or by Dormand–Prince 5(4) on the first-order system (damped). The
//! steps land on every bunton crossing of a plate in contact (the kink of the force law in ξ,
//! and of a misaligned face). Every step ends in a solve with the force law's slopes (a
//! Runge–Kutta step's last stage is its end; a Taylor step's end is solved from the tension's
//! series): the node from which each contact's maxima are located (`sustained::maxima`). A
//! Runge–Kutta step is spanned by the quintic Hermite of position, velocity and acceleration
//! at its ends. A step in which a face would start or end a contact has the event located on
//! its polynomial (Illinois' regula falsi) and is taken again from its start with the length
//! that lands on it (a Taylor step by summing its series there), so that the state at every
//! event is the integrator's own.
//!
//! ## Dashpot release
//! With ζ > 0 the plate leaves the guide where `F̄` reaches 0 while `δ > 0`: the massless guide
//! then recovers through its own dashpot, slower than the plate departs, and the elastic
//! energy it still held is dissipated (counted with the dashpot's work in the energy balance).
//! A face that has left becomes able to start a new contact once its penetration is ≤ 0
//! again (it is *armed*). Within a step a face not yet armed is searched for where it comes
//! clear and for a strike after that, so that a face left at its contact's end with δ a
//! rounding above 0 (or a damped release) that strikes again within one step starts its
//! contact there (engine 0.8.1 looked at such a face only at step ends, and a plate could
//! run through its guide).
//!
//! ## Approximations flagged
//! Two plates on adjacent spans of one guide share the bunton between them; each span's law
//! is used alone (counted in the result). Two plates on the *same* span of one guide end the
//! run with [`SustainedError::TwoPlatesOnOneSpan`].
//!
//! ## Events between the checked points
//! A step's penetrations are looked at its quarter points; where none changes sign there, the
//! penetration along the step (the plate's polynomial less the guide face's line) is searched in
//! the Bernstein basis (`sustained::bernstein`) for a grazing contact, or a contact letting go
//! and striking again, between them: found down to 1/4096 of a step, and the step retaken onto
//! it like any event (the test `a_grazing_contact_between_the_checked_points_is_found`). Not
//! searched: the end of a damped contact, whose event function (the force with its dashpot)
//! is not a polynomial along the step. A face whose
//! penetration at a step's start is farther from 0 than its plate can move along the step (a
//! bound of the step's polynomial) plus its guide's drift is not checked at all: it cannot change
//! sign there, so the events are the same, found without interpolating (most faces of most
//! steps are deep in contact or well clear).

use super::maxima::{self, Node};
use super::request::{NormalisedSustained, SustainedModel};
pub use super::segment::{FaceKinematics, FaceLoad, Maximum, Segment};
use super::shaft::Shaft;
use super::sides::{Face, Guide, Plate, FACES};
use super::taylor::{self, Expand, Expansion, FaceStart, PathCoefficients, StepStart};
use super::{floor_to_i64, SustainedError};
use crate::engine::compliance::Station;
use crate::engine::force::{
    ContactState, ForceLaw, Stop, TensionPredictor, STAGE_TENSION_TOLERANCE, TENSION_TOLERANCE,
};
use crate::engine::integrate::{evaluation_cost, inverse_fifth_root, STEP_SAFETY};

/// The maxima of a contact over one span it crossed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpanPiece {
    /// The span.
    pub span: i64,
    /// Largest force on the bunton below (level `span`).
    pub bunton_below: Maximum,
    /// Largest force on the bunton above (level `span + 1`).
    pub bunton_above: Maximum,
    /// Largest bending moment at the plate.
    pub bending_moment: Maximum,
}

/// One contact of a plate face with a guide (dimensionless).
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// The face.
    pub face: Face,
    /// `τ` at the start and end.
    pub tau: [f64; 2],
    /// Segments `first..last` it spans.
    pub segments: std::ops::Range<usize>,
    /// The span the plate was on at the start.
    pub span: i64,
    /// `δ'` at the start (into the guide).
    pub impact_velocity: f64,
    /// `−δ'` at the end (away from the guide).
    pub rebound_velocity: f64,
    /// Lateral kinetic energy of the skip at the end (units `k_g·I/A`).
    pub kinetic_energy_after: f64,
    /// `false` for a contact still in progress when the run reached its hoisting distance: its
    /// end is the run's end, its `rebound_velocity` the plate's velocity away from the guide
    /// there (it may be negative), its maxima those reached until then.
    pub ended: bool,
    /// Elastic energy still held by the guide where a damped contact released (dissipated).
    pub released_strain_energy: f64,
    /// Largest contact force `F̄`.
    pub max_skip_force: Maximum,
    /// Largest penetration `δ`.
    pub max_penetration: Maximum,
    /// Maxima per span crossed.
    pub pieces: Vec<SpanPiece>,
}

/// What the run cost.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RunEffort {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected_steps: usize,
    /// Force-law solves.
    pub force_solves: usize,
    /// Fourier terms evaluated.
    pub work: u64,
    /// Sum of accepted local error estimates (relative).
    pub error_estimate: f64,
}

/// A computed run: its segments, contacts and everything needed to read it back.
#[derive(Debug, Clone)]
pub struct Run {
    /// The single-event force law of every span.
    pub law: ForceLaw,
    /// The guide faces.
    pub shaft: Shaft,
    /// Plates simulated (1: corner, 2: rigid skip).
    pub plates: usize,
    /// Mobility `G_jk`.
    pub mobility: [[f64; 2]; 2],
    /// Mass matrix `G⁻¹` (kinetic energy `½·v·M·v`).
    pub mass: [[f64; 2]; 2],
    /// Dimensionless hoisting speed `V̄s`.
    pub v_bar: f64,
    /// Position of each plate at `τ = 0`, spans above level 0.
    pub xi0: [f64; 2],
    /// Clearances `C_A`, `C_B` (dimensionless).
    pub clearance: [f64; 2],
    /// `2ζ`: the dashpot constant in these units.
    pub dashpot: f64,
    /// `τ` at which the hoisting distance is reached.
    pub tau_distance: f64,
    /// Segments in order.
    pub segments: Vec<Segment>,
    /// Contacts in order of start.
    pub contacts: Vec<Contact>,
    /// Times two plates loaded adjacent spans of one guide at once.
    pub adjacent_overlaps: usize,
    /// `τ` over which they did.
    pub adjacent_overlap_tau: f64,
    /// Effort.
    pub effort: RunEffort,
    /// The integrator in contact (see `SustainedAccuracy::method`).
    pub method: &'static str,
}

impl Run {
    /// The segment holding `tau` (the last one whose start is ≤ `tau`).
    pub fn segment_of(&self, tau: f64) -> usize {
        let index = self.segments.partition_point(|s| s.tau[0] <= tau);
        index.saturating_sub(1).min(self.segments.len().saturating_sub(1))
    }

    /// `τ` at the end of the run.
    pub fn tau_end(&self) -> f64 {
        self.segments.last().map_or(0.0, |s| s.tau[1])
    }

    /// Lateral kinetic energy `½·v·M·v`.
    pub fn kinetic_energy(&self, v: &[f64; 2]) -> f64 {
        let mut e = 0.0;
        for j in 0..self.plates {
            for k in 0..self.plates {
                e += 0.5 * v[j] * self.mass[j][k] * v[k];
            }
        }
        e
    }

    /// Position of plate `j` along the shaft at `tau`, spans above level 0.
    #[inline]
    pub fn xi(&self, plate: usize, tau: f64) -> f64 {
        self.guides().xi(plate, tau)
    }

    /// Kinematics of `face` at `tau` given the plate's `y`, `v`, on `span` (or the span
    /// containing the position when `None`).
    pub fn kinematics(&self, face: Face, y: f64, v: f64, tau: f64, span: Option<i64>) -> FaceKinematics {
        self.guides().kinematics(face, y, v, tau, span)
    }

    /// The run's guides.
    fn guides(&self) -> Guides<'_> {
        Guides { shaft: &self.shaft, xi0: self.xi0, v_bar: self.v_bar, clearance: self.clearance }
    }

    /// The loads of `face` at `tau` read from segment `segment`.
    pub fn load_at(&self, segment: usize, face: Face, tau: f64) -> FaceLoad {
        let s = &self.segments[segment];
        let (y, v) = s.state_at(tau);
        let j = face.plate.index();
        let k = self.kinematics(face, y[j], v[j], tau, Some(s.span[j]));
        load(&self.law, self.dashpot, k)
    }

    /// Plate positions and velocities at `tau`.
    pub fn state_at(&self, tau: f64) -> ([f64; 2], [f64; 2]) {
        let i = self.segment_of(tau);
        self.segments[i].state_at(tau)
    }
}

/// The guide faces the plates move between, and where the plates are along them: the shaft's
/// offsets, the plates' positions `ξ = ξ0 + V̄s·τ` and the clearances. Everything that turns a
/// plate's lateral position into a face's penetration reads it (the integrator's stages, the
/// event searches, free flight, the maxima), so it travels as one value.
#[derive(Clone, Copy)]
struct Guides<'a> {
    shaft: &'a Shaft,
    xi0: [f64; 2],
    v_bar: f64,
    clearance: [f64; 2],
}

impl Guides<'_> {
    /// Position of plate `j` along the shaft at `tau`, spans above level 0.
    #[inline(always)]
    fn xi(&self, j: usize, tau: f64) -> f64 {
        self.xi0[j] + self.v_bar * tau
    }

    /// When plate `j` is at bunton level `level` (the inverse of [`Guides::xi`]).
    #[inline(always)]
    fn tau_at_level(&self, j: usize, level: i64) -> f64 {
        (level as f64 - self.xi0[j]) / self.v_bar
    }

    /// Kinematics of `face` at `tau` given its plate's `y`, `v`, on `span` (or the span
    /// containing the position when `None`).
    #[inline]
    fn kinematics(&self, face: Face, y: f64, v: f64, tau: f64, span: Option<i64>) -> FaceKinematics {
        let xi = self.xi(face.plate.index(), tau);
        let span = span.unwrap_or_else(|| floor_to_i64(xi));
        let (offset, slope) = self.shaft.on_span(face.guide, span, xi);
        let (penetration, penetration_rate) = match face.guide {
            Guide::A => (y - self.clearance[0] - offset, v - slope * self.v_bar),
            Guide::B => (-y - self.clearance[1] + offset, -v + slope * self.v_bar),
        };
        FaceKinematics {
            penetration,
            penetration_rate,
            xi,
            xi_in_span: (xi - span as f64).clamp(0.0, 1.0),
            span,
        }
    }
}

fn load(law: &ForceLaw, dashpot: f64, k: FaceKinematics) -> FaceLoad {
    if k.penetration <= 0.0 {
        return FaceLoad::none(k);
    }
    let mut hint = 0.0;
    let state = law.solve(&Station::new(k.xi_in_span), k.penetration, &mut hint);
    FaceLoad::from_state(law, dashpot, k, &state)
}

/// Dormand–Prince 5(4) tableau (Hairer, Nørsett & Wanner, *Solving ODEs I*, II.5).
const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
    [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
];
/// `b − b̂`: the embedded error weights (stage 7 included).
const E: [f64; 7] =
    [71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0];

/// The state `[y_top, y_bot, v_top, v_bot]`.
type State = [f64; 4];

/// The moving parts of the integration.
struct Integrator<'a> {
    law: ForceLaw,
    guides: Guides<'a>,
    plates: usize,
    mobility: [[f64; 2]; 2],
    dashpot: f64,
    /// Warm starts of each face's tension solve: the last solved `q`, and the tangent plane of
    /// `q(|δ|, ξ)` there, which predicts the next stage's `q` far better (a face not solved
    /// yet has the default, which predicts 0).
    hints: [f64; 4],
    predictors: [TensionPredictor; 4],
    solves: usize,
    work: u64,
    evaluation_cost: u64,
    /// The last right-hand side's face forces and states (stage 7 = the step's end).
    last_forces: [f64; 4],
    last_states: [Option<ContactState>; 4],
    /// The Taylor-series steps' series arithmetic (`None`: this law has none, see
    /// [`taylor::expander`]; a damped run never uses it), and the current step's series.
    expander: Option<Box<dyn Expand>>,
    expansion: Box<Expansion>,
    /// Each loaded plate's station at the last instant prepared (a step's end, or a node):
    /// where the next Taylor step starts, whose series need it again.
    stations: [Option<Station>; 2],
}

/// The faces in contact along a step, in index order: the list every stage's right-hand side
/// walks (instead of testing all four faces at each stage).
#[derive(Clone, Copy)]
struct LoadedFaces {
    faces: [usize; 4],
    count: usize,
    /// Whether a face of plate `j` is among them (its load position is needed).
    plate_loaded: [bool; 2],
}

impl LoadedFaces {
    fn of(active: &[bool; 4]) -> LoadedFaces {
        let mut loaded = LoadedFaces { faces: [0; 4], count: 0, plate_loaded: [false; 2] };
        for (f, &on) in active.iter().enumerate() {
            if on {
                loaded.faces[loaded.count] = f;
                loaded.count += 1;
                loaded.plate_loaded[FACES[f].plate.index()] = true;
            }
        }
        loaded
    }

    fn faces(&self) -> &[usize] {
        &self.faces[..self.count]
    }
}

/// A plate's load position at one instant: its unwrapped `ξ` and the [`Station`] of its
/// fractional position in the span, which every solve there shares.
///
/// A step's stage instants are known when it starts, so their stations (a sine and cosine
/// each) are computed together before the stages: independent of each other and of the
/// forces, they then overlap in the processor instead of sitting on the chain of stages, each
/// of which waits on the force of the one before (as the single-event integrator does).
#[derive(Clone, Copy)]
struct PlateInstant {
    xi: f64,
    station: Station,
}

impl Integrator<'_> {
    /// The load positions of the loaded plates at `tau`, on `span` (the others are not used).
    #[inline(always)]
    fn instants(&self, tau: f64, loaded: &LoadedFaces, span: &[i64; 2]) -> [PlateInstant; 2] {
        let xi = [self.guides.xi(0, tau), self.guides.xi(1, tau)];
        let in_span = |j: usize| (xi[j] - span[j] as f64).clamp(0.0, 1.0);
        let [top, bottom] = match loaded.plate_loaded {
            [true, true] => Station::pair([in_span(0), in_span(1)]),
            [true, false] => [Station::new(in_span(0)), Station::BUNTON],
            [false, true] => [Station::BUNTON, Station::new(in_span(1))],
            [false, false] => [Station::BUNTON; 2],
        };
        [PlateInstant { xi: xi[0], station: top }, PlateInstant { xi: xi[1], station: bottom }]
    }

    /// The kinematics of `face` at `tau` in state `z`, its plate on `span`.
    #[inline(always)]
    fn face_kinematics(&self, face: Face, z: &State, tau: f64, span: i64) -> FaceKinematics {
        let j = face.plate.index();
        self.guides.kinematics(face, z[j], z[2 + j], tau, Some(span))
    }

    /// What every evaluation of a step (or a node) with faces `active` shares: the faces in
    /// contact, the loaded plates' positions at the `N` instants `tau + offsets[i]·h`, and no
    /// node state left for a face not in contact (a step's last stage keeps only its own).
    #[inline(always)]
    fn prepare<const N: usize>(
        &mut self,
        tau: f64,
        h: f64,
        offsets: &[f64],
        active: &[bool; 4],
        span: &[i64; 2],
    ) -> (LoadedFaces, [[PlateInstant; 2]; N]) {
        let loaded = LoadedFaces::of(active);
        let instants: [[PlateInstant; 2]; N] =
            std::array::from_fn(|i| self.instants(tau + offsets[i] * h, &loaded, span));
        if let Some(last) = instants.last() {
            self.stations = std::array::from_fn(|j| loaded.plate_loaded[j].then_some(last[j].station));
        }
        for (f, state) in self.last_states.iter_mut().enumerate() {
            if !active[f] {
                *state = None;
            }
        }
        (loaded, instants)
    }

    /// Accelerations at `(tau, z)` with faces `active`, the plates on `span`: the nodes' right-hand
    /// side, with the force law's ξ-slopes (the states the maxima's searches read their rates
    /// from, see [`maxima`]).
    fn node_acceleration(&mut self, tau: f64, z: &State, active: &[bool; 4], span: &[i64; 2]) -> [f64; 2] {
        let (loaded, [instants]) = self.prepare(tau, 0.0, &[0.0], active, span);
        self.acceleration::<true>(tau, z, &loaded, &instants, span)
    }

    /// Accelerations at `(tau, z)` with the faces `loaded` in contact, at the plates' `instants`, on `span`.
    /// With `SLOPES` the solves carry the force law's ξ-slopes and are kept in `last_states`:
    /// the nodes' solves (see [`maxima`]).
    fn acceleration<const SLOPES: bool>(
        &mut self,
        tau: f64,
        z: &State,
        loaded: &LoadedFaces,
        instants: &[PlateInstant; 2],
        span: &[i64; 2],
    ) -> [f64; 2] {
        let mut plate_force = [0.0; 2];
        // The stages only pass their force on: they stop once q or the force is within 1e-9
        // (as the single-event integrator's stages), ~1e-12 of a step's end at the steps taken.
        let stop = Stop::TensionOrForce(STAGE_TENSION_TOLERANCE);
        if let &[first, second] = loaded.faces() {
            // Both plates in contact (or, never in practice, one plate on both guides): the
            // two solves side by side, each to the bit what it is alone.
            let (plate_first, plate_second) = (FACES[first].plate.index(), FACES[second].plate.index());
            let k_first = self.face_kinematics(FACES[first], z, tau, span[plate_first]);
            let k_second = self.face_kinematics(FACES[second], z, tau, span[plate_second]);
            let (xi_first, xi_second) = (instants[plate_first].xi, instants[plate_second].xi);
            let mut hints = [
                self.predictors[first].predict(k_first.penetration, xi_first),
                self.predictors[second].predict(k_second.penetration, xi_second),
            ];
            let [(state_first, evaluations_first), (state_second, evaluations_second)] =
                self.law.solve_pair::<SLOPES>(
                    [&instants[plate_first].station, &instants[plate_second].station],
                    [k_first.penetration, k_second.penetration],
                    &mut hints,
                    stop,
                );
            [self.hints[first], self.hints[second]] = hints;
            self.take_solve::<SLOPES>(
                first,
                &k_first,
                xi_first,
                state_first,
                evaluations_first,
                &mut plate_force,
            );
            self.take_solve::<SLOPES>(
                second,
                &k_second,
                xi_second,
                state_second,
                evaluations_second,
                &mut plate_force,
            );
        } else {
            for &f in loaded.faces() {
                let plate = FACES[f].plate.index();
                let k = self.face_kinematics(FACES[f], z, tau, span[plate]);
                let xi = instants[plate].xi;
                self.hints[f] = self.predictors[f].predict(k.penetration, xi);
                let (state, evaluations) = self.law.solve_counted::<SLOPES>(
                    &instants[plate].station,
                    k.penetration,
                    &mut self.hints[f],
                    stop,
                );
                self.take_solve::<SLOPES>(f, &k, xi, state, evaluations, &mut plate_force);
            }
        }
        let mut a = [0.0; 2];
        for (j, a_j) in a.iter_mut().enumerate().take(self.plates) {
            for (k, force) in plate_force.iter().enumerate().take(self.plates) {
                *a_j += self.mobility[j][k] * force;
            }
        }
        a
    }

    /// Takes face `f`'s solved `state` (at kinematics `k`, load position `xi`) into the warm start
    /// of its next solve, the work count, the last forces (and states, with `SLOPES`) and its
    /// plate's force.
    #[inline(always)]
    fn take_solve<const SLOPES: bool>(
        &mut self,
        f: usize,
        k: &FaceKinematics,
        xi: f64,
        state: ContactState,
        evaluations: usize,
        plate_force: &mut [f64; 2],
    ) {
        let face = FACES[f];
        self.predictors[f] = TensionPredictor::new(k.penetration, xi, &state);
        self.solves += 1;
        self.work += evaluations as u64 * self.evaluation_cost;
        // The odd continuation: smooth through δ = 0 (the end is located, never stepped over).
        let force = state.skip_force + self.dashpot * k.penetration_rate;
        self.last_forces[f] = force;
        if SLOPES {
            self.last_states[f] = Some(state);
        }
        let sign = match face.guide {
            Guide::A => -1.0,
            Guide::B => 1.0,
        };
        plate_force[face.plate.index()] += sign * force;
    }

    /// Appends the node at `tau` (state `z`, plates on `spans`) to the current piece of
    /// every open contact that has none there yet, from the state the last right-hand side
    /// solved at `tau` (the step's last stage, or the node's own evaluation): no solve.
    fn record_nodes(&self, open: &mut [Option<Open>; 4], z: &State, tau: f64, spans: &[i64; 2]) {
        for (f, o) in open.iter_mut().enumerate() {
            let Some(o) = o else { continue };
            let piece = o.pieces.last_mut().expect("a contact has a piece");
            if piece.nodes.last().is_some_and(|n| n.tau >= tau) {
                continue;
            }
            let face = FACES[f];
            let j = face.plate.index();
            let k = self.face_kinematics(face, z, tau, spans[j]);
            let state = self.last_states[f].expect("an open contact's face is solved at every node");
            piece.nodes.push(maxima::node(&self.law, self.dashpot, self.guides.v_bar, tau, k, &state));
        }
    }

    /// One Dormand–Prince step of length `h` from `(tau, z)` with acceleration `a0` there.
    /// Returns the end state, its acceleration, and the error estimate per component.
    fn step(
        &mut self,
        tau: f64,
        z: &State,
        a0: [f64; 2],
        h: f64,
        active: &[bool; 4],
        span: &[i64; 2],
    ) -> (State, [f64; 2], State) {
        let derivative = |z: &State, a: [f64; 2]| -> State { [z[2], z[3], a[0], a[1]] };
        let (loaded, instants) = self.prepare::<6>(tau, h, &C[1..], active, span);
        let mut k: [State; 7] = [[0.0; 4]; 7];
        k[0] = derivative(z, a0);
        for stage in 1..7 {
            let mut zs = *z;
            for (i, zi) in zs.iter_mut().enumerate() {
                let mut sum = 0.0;
                for (previous, weight) in A[stage].iter().enumerate().take(stage) {
                    sum += weight * k[previous][i];
                }
                *zi += h * sum;
            }
            // Stage 7 is the step's end: a node (see `acceleration`).
            let a = if stage == 6 {
                self.acceleration::<true>(tau + C[stage] * h, &zs, &loaded, &instants[stage - 1], span)
            } else {
                self.acceleration::<false>(tau + C[stage] * h, &zs, &loaded, &instants[stage - 1], span)
            };
            k[stage] = derivative(&zs, a);
        }
        // Stage 7 is evaluated at the 5th-order solution itself (FSAL).
        let mut end = *z;
        for (i, zi) in end.iter_mut().enumerate() {
            let mut sum = 0.0;
            for (stage, weight) in A[6].iter().enumerate() {
                sum += weight * k[stage][i];
            }
            *zi += h * sum;
        }
        let mut error = [0.0; 4];
        for (i, e) in error.iter_mut().enumerate() {
            let mut sum = 0.0;
            for (stage, weight) in E.iter().enumerate() {
                sum += weight * k[stage][i];
            }
            *e = h * sum;
        }
        (end, [k[6][2], k[6][3]], error)
    }
}

impl Integrator<'_> {
    /// One step of the single-event engine's Runge–Kutta–Nyström pair RKN6(4)6FM (see
    /// [`crate::engine::integrate`]) of length `h` from `(tau, z)`, acceleration `a0` there;
    /// the same answer as [`Integrator::step`]. Only for undamped loaded: the pair is for
    /// `Y'' = f(τ, Y)`, and without a dashpot the forces depend on the plates' positions and
    /// the time alone (the velocity a stage is given is the step's start's, which nothing
    /// reads). Five force solves per step against Dormand–Prince's six, and a sixth-order
    /// solution: on the datum skip it took 16 % fewer steps than Dormand–Prince at the same
    /// tolerance and erred ~1000× less, so the default tolerance could be loosened 100× for
    /// still smaller errors (see [`super::request::DEFAULT_SUSTAINED_TOLERANCE`]).
    fn nystrom_step(
        &mut self,
        tau: f64,
        z: &State,
        a0: [f64; 2],
        h: f64,
        active: &[bool; 4],
        span: &[i64; 2],
    ) -> (State, [f64; 2], State) {
        use crate::engine::integrate::rkn6::{A, BP, C, E, EP, LAST};
        // (Stage 0 is the step's start, whose acceleration is given.)
        let (loaded, instants) = self.prepare::<LAST>(tau, h, &C[1..], active, span);
        let mut k = [[0.0; 2]; LAST + 1];
        k[0] = a0;
        let mut stage_state = *z;
        for stage in 1..LAST + 1 {
            for j in 0..2 {
                let mut sum = 0.0;
                for (previous, weight) in A[stage].iter().enumerate().take(stage) {
                    sum += weight * k[previous][j];
                }
                stage_state[j] = z[j] + h * (C[stage] * z[2 + j] + h * sum);
            }
            // The last stage is the step's end: a node (see `acceleration`).
            k[stage] = if stage == LAST {
                self.acceleration::<true>(
                    tau + C[stage] * h,
                    &stage_state,
                    &loaded,
                    &instants[stage - 1],
                    span,
                )
            } else {
                self.acceleration::<false>(
                    tau + C[stage] * h,
                    &stage_state,
                    &loaded,
                    &instants[stage - 1],
                    span,
                )
            };
        }
        let mut end = stage_state;
        let mut error = [0.0; 4];
        for j in 0..2 {
            let (mut velocity, mut position_error, mut velocity_error) = (0.0, 0.0, 0.0);
            for stage in 0..LAST + 1 {
                velocity += BP[stage] * k[stage][j];
                position_error += E[stage] * k[stage][j];
                velocity_error += EP[stage] * k[stage][j];
            }
            end[2 + j] = z[2 + j] + h * velocity;
            error[j] = h * h * position_error;
            error[2 + j] = h * velocity_error;
        }
        (end, k[LAST], error)
    }

    /// The series of a Taylor step from `(tau, z)`, acceleration `a0` there (the node's), with
    /// faces `active` on `span`: the step's bound for the tolerances of position and velocity
    /// (see [`Expansion::step_bound`]), or `None` where there is no Taylor step (no series for
    /// this law, a dashpot, or series that are not finite) and the Runge–Kutta step is taken.
    fn expand(
        &mut self,
        tau: f64,
        z: &State,
        a0: [f64; 2],
        active: &[bool; 4],
        span: &[i64; 2],
        tolerances: (f64, f64),
    ) -> Option<f64> {
        self.expansion.tau = f64::NAN;
        if self.dashpot != 0.0 {
            return None;
        }
        let expander = self.expander.as_mut()?;
        let mut faces = [FaceStart::UNUSED; 4];
        let mut count = 0;
        for (f, &on) in active.iter().enumerate() {
            if !on {
                continue;
            }
            let face = FACES[f];
            let j = face.plate.index();
            let k = self.guides.kinematics(face, z[j], z[2 + j], tau, Some(span[j]));
            // (The station the step's start was solved at, if it is this one.)
            let station = match self.stations[j] {
                Some(known) if known.xi == Station::position(k.xi_in_span) => known,
                _ => Station::new(k.xi_in_span),
            };
            let tension = self.last_states[f]?.tension;
            faces[count] = FaceStart {
                plate: j,
                sign: match face.guide {
                    Guide::A => 1.0,
                    Guide::B => -1.0,
                },
                station,
                penetration: k.penetration,
                penetration_rate: k.penetration_rate,
                tension,
            };
            count += 1;
        }
        if count == 0 {
            return None;
        }
        let start = StepStart {
            law: &self.law,
            tau,
            z,
            a0,
            faces: &faces[..count],
            mobility: &self.mobility,
            xi_rate: self.guides.v_bar,
        };
        expander.expand(&start, &mut self.expansion);
        self.work += (taylor::ORDER as u64) * self.evaluation_cost * count as u64;
        let bound = self.expansion.step_bound(self.plates, tolerances.0, tolerances.1);
        let finite = self.expansion.plates.iter().flatten().all(|c| c.is_finite());
        if !(bound > 0.0 && bound.is_finite() && finite) {
            return None;
        }
        self.expansion.tau = tau;
        Some(bound)
    }

    /// The Taylor step of length `h` from the current expansion (see [`Integrator::expand`]):
    /// the series summed at `h`, and the step's end solved with the force law's slopes (a
    /// node, as the Runge–Kutta steps' last stage), warm-started from the tension's series.
    /// The error estimate is the last term's.
    fn taylor_step(
        &mut self,
        tau: f64,
        h: f64,
        active: &[bool; 4],
        span: &[i64; 2],
    ) -> (State, [f64; 2], State) {
        let mut end = [0.0; 4];
        let mut error = [0.0; 4];
        for j in 0..self.plates {
            let (y, v) = self.expansion.state_at(j, h);
            end[j] = y;
            end[2 + j] = v;
            let (position_error, velocity_error) = self.expansion.truncation(j, h);
            error[j] = position_error;
            error[2 + j] = velocity_error;
        }
        if let Some(expander) = &self.expander {
            let loaded = active.iter().filter(|&&on| on).count();
            let mut tensions = expander.tensions_at(loaded, h).into_iter();
            for (predictor, _) in self.predictors.iter_mut().zip(active).filter(|(_, &on)| on) {
                *predictor = TensionPredictor::constant(tensions.next().expect("a tension per loaded face"));
            }
        }
        let (loaded, [instants]) = self.prepare(tau + h, 0.0, &[0.0], active, span);
        let a = self.acceleration::<true>(tau + h, &end, &loaded, &instants, span);
        (end, a, error)
    }

    /// Writes the current Taylor step's paths over `[tau, tau + h]` into `path`, if the step
    /// from `tau` is one (`None` otherwise).
    fn write_path(&self, tau: f64, h: f64, path: &mut Option<[PathCoefficients; 2]>) {
        if self.expansion.tau == tau {
            self.expansion.write_paths(h, path.insert([[0.0; taylor::ORDER + 1]; 2]));
        } else {
            *path = None;
        }
    }

    /// One step by the method for these contacts: a Taylor step where [`Integrator::expand`]
    /// has just expanded from `tau`; otherwise [`Integrator::nystrom_step`] without a
    /// dashpot, [`Integrator::step`] (Dormand–Prince on the first-order system) with one.
    #[allow(clippy::too_many_arguments)]
    fn advance(
        &mut self,
        tau: f64,
        z: &State,
        a0: [f64; 2],
        h: f64,
        active: &[bool; 4],
        span: &[i64; 2],
    ) -> (State, [f64; 2], State) {
        if self.expansion.tau == tau {
            self.taylor_step(tau, h, active, span)
        } else if self.dashpot == 0.0 {
            self.nystrom_step(tau, z, a0, h, active, span)
        } else {
            self.step(tau, z, a0, h, active, span)
        }
    }
}

/// Illinois' regula falsi for a root of `f` on `[a, b]` with `f(a) > 0 ≥ f(b)` (or the
/// reverse): to an abscissa within `tolerance`.
fn root(
    mut a: f64,
    mut fa: f64,
    mut b: f64,
    mut fb: f64,
    tolerance: f64,
    mut f: impl FnMut(f64) -> f64,
) -> f64 {
    if fb == 0.0 {
        return b;
    }
    let mut side = 0;
    for _ in 0..200 {
        if (b - a).abs() <= tolerance {
            break;
        }
        let mut c = (a * fb - b * fa) / (fb - fa);
        if !(c > a.min(b) && c < a.max(b)) {
            c = 0.5 * (a + b);
        }
        let fc = f(c);
        if fc == 0.0 {
            return c;
        }
        if (fc > 0.0) == (fa > 0.0) {
            a = c;
            fa = fc;
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        } else {
            b = c;
            fb = fc;
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        }
    }
    // The point at or just past the root (the sign of b's side).
    b
}

/// A contact being followed.
struct Open {
    contact: usize,
    /// Per span crossed: its nodes (see [`maxima`]).
    pieces: Vec<OpenPiece>,
    velocity_scale: f64,
}

/// A contact's stay on one span: the first segment on it, and its nodes (the first at the
/// start of that segment, then one at the end of each).
struct OpenPiece {
    span: i64,
    segments_from: usize,
    nodes: Vec<Node>,
}

impl OpenPiece {
    fn new(span: i64, segments_from: usize) -> OpenPiece {
        OpenPiece { span, segments_from, nodes: Vec::with_capacity(64) }
    }
}

/// The plates-on-adjacent-spans state `now`, with each guide's new sharing (false before,
/// true now) counted in `overlaps`: wherever it begins — a contact starting, or a plate in
/// contact crossing a bunton onto the span next to the other's (0.7.1 counted only the
/// first, and reported "0 times" over runs that spent 2 % of their length so).
fn count_adjacent(before: [bool; 2], now: [bool; 2], overlaps: &mut usize) -> [bool; 2] {
    *overlaps += (0..2).filter(|&g| now[g] && !before[g]).count();
    now
}

/// The bottom plate's position at the start (rigid skip, dimensionless): the middle of its
/// free play at its level, plus the offset asked for; an error where a misaligned guide
/// reaches into it there.
fn bottom_plate_start(
    case: &NormalisedSustained,
    shaft: &Shaft,
    xi_bottom: f64,
    clearance: [f64; 2],
    length: f64,
) -> Result<f64, SustainedError> {
    let (e_a, _) = shaft.at(Guide::A, xi_bottom);
    let (e_b, _) = shaft.at(Guide::B, xi_bottom);
    let middle = 0.5 * ((clearance[0] + e_a) + (-clearance[1] + e_b));
    let y = middle + case.bottom_plate_offset_m / length;
    clear_of_guides(Plate::Bottom, y, &[Guide::A, Guide::B], shaft, xi_bottom, clearance, length)?;
    Ok(y)
}

/// The top plate's lateral position and velocity at the start (dimensionless): touching its
/// first impact's guide and moving into it at `Ẏ0`; an error where the opposite guide, misaligned,
/// reaches into it there.
fn top_plate_start(
    case: &NormalisedSustained,
    shaft: &Shaft,
    xi_top: f64,
    clearance: [f64; 2],
    length: f64,
) -> Result<(f64, f64), SustainedError> {
    let (offset, slope) = shaft.at(case.first_impact_guide, xi_top);
    let (y_dot0, v_bar) = (case.first_impact.y_dot0, case.first_impact.v_bar);
    // (Written so that the start on B is the exact mirror of the start on A.)
    let (y, v, opposite) = match case.first_impact_guide {
        Guide::A => (clearance[0] + offset, y_dot0 + slope * v_bar, Guide::B),
        Guide::B => (-clearance[1] + offset, -y_dot0 + slope * v_bar, Guide::A),
    };
    clear_of_guides(Plate::Top, y, &[opposite], shaft, xi_top, clearance, length)?;
    Ok((y, v))
}

/// `Err` when `plate` at lateral position `y` (dimensionless), at `xi`, penetrates any of
/// `guides` (touching counts): its faces' penetrations as in the module documentation, "Faces
/// and forces".
fn clear_of_guides(
    plate: Plate,
    y: f64,
    guides: &[Guide],
    shaft: &Shaft,
    xi: f64,
    clearance: [f64; 2],
    length: f64,
) -> Result<(), SustainedError> {
    for &guide in guides {
        let (offset, _) = shaft.at(guide, xi);
        let penetration = match guide {
            Guide::A => y - clearance[0] - offset,
            Guide::B => -y - clearance[1] + offset,
        };
        if penetration >= 0.0 {
            return Err(SustainedError::StartsInContact {
                plate: plate.name().to_string(),
                guide: guide.name().to_string(),
                penetration_m: penetration * length,
            });
        }
    }
    Ok(())
}

/// `Err` when the guides close the free play at a bunton level either plate passes (from the
/// level below its start to the one above its end): the faces would cross there.
fn free_play_open(
    case: &NormalisedSustained,
    shaft: &Shaft,
    clearance: [f64; 2],
) -> Result<(), SustainedError> {
    let starts = match case.model {
        SustainedModel::Corner => vec![case.first_impact.xi0],
        SustainedModel::RigidSkip => {
            vec![case.first_impact.xi0, case.first_impact.xi0 - case.plate_spacing_spans()]
        }
    };
    let mut levels: Vec<i64> =
        starts.iter().flat_map(|&xi| xi.floor() as i64..=(xi + case.spans).floor() as i64 + 1).collect();
    levels.sort_unstable();
    levels.dedup();
    match shaft.narrowest_free_play(clearance, levels) {
        Some((level, free_play)) if free_play <= 0.0 => {
            Err(SustainedError::FreePlayClosed { level, free_play_m: free_play * case.scales.length_m })
        }
        _ => Ok(()),
    }
}

/// Whether `case` can start: `Err` when a plate would start inside a guide (a misalignment
/// reaching into the free play), or the guides close the free play anywhere the plates pass —
/// the checks [`run`] makes first, here without running, so that a Monte Carlo study can look
/// at every seed's shaft before it starts (and a run's request be refused at its field).
pub fn check_start(case: &NormalisedSustained) -> Result<(), SustainedError> {
    let length = case.scales.length_m;
    let clearance = [case.clearance_a_m / length, case.clearance_b_m / length];
    // The run's own shaft, and the same checks in the same order as `run` makes them.
    let (lowest, highest) = case.bunton_levels();
    let shaft = Shaft::new(&case.misalignment, lowest, highest, length);
    let xi_top = case.first_impact.xi0;
    top_plate_start(case, &shaft, xi_top, clearance, length)?;
    if case.model == SustainedModel::RigidSkip {
        let xi_bottom = xi_top - case.plate_spacing_spans();
        bottom_plate_start(case, &shaft, xi_bottom, clearance, length)?;
    }
    free_play_open(case, &shaft, clearance)
}

/// Runs `case`. See the module documentation.
pub fn run(case: &NormalisedSustained, progress: &dyn Fn(f64) -> bool) -> Result<Run, SustainedError> {
    let scales = &case.scales;
    let length = scales.length_m;
    let velocity = scales.velocity_m_s;
    let span_m = scales.span_m;
    let law = case.span_law.force_law();
    let (lowest, highest) = case.bunton_levels();
    let shaft = Shaft::new(&case.misalignment, lowest, highest, length);
    let skip = &case.skip;
    let m_e = skip.effective_mass_kg;
    let (plates, arms) = match case.model {
        SustainedModel::Corner => (1, [skip.top_plate_above_cg_m, 0.0]),
        SustainedModel::RigidSkip => (2, [skip.top_plate_above_cg_m, -skip.bottom_plate_below_cg_m]),
    };
    let mut mobility = [[0.0; 2]; 2];
    let mut mass = [[0.0; 2]; 2];
    match case.model {
        SustainedModel::Corner => {
            mobility[0][0] = 1.0;
            mass[0][0] = 1.0;
        }
        SustainedModel::RigidSkip => {
            for j in 0..2 {
                for k in 0..2 {
                    mobility[j][k] = m_e * (1.0 / skip.mass_kg + arms[j] * arms[k] / skip.inertia_kg_m2);
                }
            }
            let det = mobility[0][0] * mobility[1][1] - mobility[0][1] * mobility[1][0];
            mass = [
                [mobility[1][1] / det, -mobility[0][1] / det],
                [-mobility[1][0] / det, mobility[0][0] / det],
            ];
        }
    }
    let v_bar = case.first_impact.v_bar;
    let xi_top = case.first_impact.xi0;
    let spacing = case.plate_spacing_spans();
    let xi0 = [xi_top, xi_top - spacing];
    let clearance = [case.clearance_a_m / length, case.clearance_b_m / length];
    let dashpot = 2.0 * case.contact_damping_ratio;
    let tau_distance = case.spans / v_bar;
    let settings = case.settings;
    let tolerance = settings.tolerance;
    let max_contact_tau = settings.max_contact_spans / v_bar;
    let work_budget = (settings.max_steps as u64).saturating_mul(600);
    let height_of = |tau: f64| tau * v_bar * span_m;

    let guides = Guides { shaft: &shaft, xi0, v_bar, clearance };
    let mut integrator = Integrator {
        law,
        guides,
        plates,
        mobility,
        dashpot,
        hints: [0.0; 4],
        predictors: [TensionPredictor::default(); 4],
        solves: 0,
        work: 0,
        evaluation_cost: evaluation_cost(law.series),
        last_forces: [0.0; 4],
        last_states: [None; 4],
        expander: if dashpot == 0.0 { taylor::expander(&law) } else { None },
        expansion: Box::new(Expansion::new()),
        stations: [None; 2],
    };

    // The start: the top plate touches its first impact's guide moving into it at Ẏ0; the
    // bottom plate where asked.
    let y_dot0 = case.first_impact.y_dot0;
    let first_face = match case.first_impact_guide {
        Guide::A => 0,
        Guide::B => 1,
    };
    let (y_top, v_top) = top_plate_start(case, &shaft, xi0[0], clearance, length)?;
    let mut z: State = [y_top, 0.0, v_top, 0.0];
    if plates == 2 {
        z[1] = bottom_plate_start(case, &shaft, xi0[1], clearance, length)?;
        z[3] = case.bottom_plate_velocity_m_s / velocity;
    }
    free_play_open(case, &shaft, clearance)?;
    let mut next_crossing = [xi0[0].floor() as i64 + 1, xi0[1].floor() as i64 + 1];
    let mut active = [false; 4];
    let mut armed = [true; 4];
    active[first_face] = true;
    armed[first_face] = false;
    let mut tau = 0.0;
    // ~50 segments a span on the datum skip: room for them from the start (growing the vector
    // would copy every segment several times), within a bound for long runs.
    let mut segments: Vec<Segment> = Vec::with_capacity(((case.spans * 64.0) as usize).clamp(64, 1 << 16));
    let mut contacts: Vec<Contact> = Vec::new();
    let mut open: [Option<Open>; 4] = [None, None, None, None];
    let mut effort = RunEffort::default();
    let mut adjacent_overlaps = 0usize;
    let mut adjacent_overlap_tau = 0.0;
    let mut adjacent_now = [false; 2];
    let initial_stiffness = law.linear_stiffness(&Station::new(xi0[0] - xi0[0].floor()));
    let period_scale = 1.0 / initial_stiffness.sqrt();
    let fresh_step = 0.05 * period_scale * (tolerance / 1e-9).powf(0.2);
    let mut h = fresh_step;
    let mut attempted = 0usize;

    let span_of = |next_crossing: &[i64; 2]| [next_crossing[0] - 1, next_crossing[1] - 1];

    // Opens the contact of face `f` at the current instant.
    let start_contact = |f: usize,
                         tau: f64,
                         z: &State,
                         spans: &[i64; 2],
                         contacts: &mut Vec<Contact>,
                         open: &mut [Option<Open>; 4],
                         segments_len: usize|
     -> Result<(), SustainedError> {
        let face = FACES[f];
        let j = face.plate.index();
        let k = guides.kinematics(face, z[j], z[2 + j], tau, Some(spans[j]));
        if contacts.len() >= settings.max_contacts {
            return Err(SustainedError::TooManyContacts {
                max_contacts: settings.max_contacts,
                height_m: height_of(tau),
            });
        }
        let impact = k.penetration_rate;
        contacts.push(Contact {
            face,
            tau: [tau, tau],
            segments: segments_len..segments_len,
            span: spans[j],
            impact_velocity: impact,
            rebound_velocity: 0.0,
            kinetic_energy_after: 0.0,
            ended: false,
            released_strain_energy: 0.0,
            max_skip_force: Maximum::default(),
            max_penetration: Maximum::default(),
            pieces: Vec::new(),
        });
        open[f] = Some(Open {
            contact: contacts.len() - 1,
            pieces: vec![OpenPiece::new(spans[j], segments_len)],
            velocity_scale: impact.abs().max(1e-6 * y_dot0),
        });
        Ok(())
    };

    // Closes the open contact of face `f` at the current instant: where it ends (`ended`), or
    // where the run reaches its distance with the contact still in progress. Returns the
    // face's penetration there (≤ 0 unless a damped plate left a guide still recovering).
    #[allow(clippy::too_many_arguments)]
    let end_contact = |f: usize,
                       ended: bool,
                       z: &State,
                       tau: f64,
                       spans: &[i64; 2],
                       contacts: &mut [Contact],
                       open: &mut [Option<Open>; 4],
                       segments: &[Segment],
                       solves: &mut usize| {
        let face = FACES[f];
        let j = face.plate.index();
        let k = guides.kinematics(face, z[j], z[2 + j], tau, Some(spans[j]));
        let o = open[f].take().expect("an active face has an open contact");
        let released = if ended && dashpot > 0.0 && k.penetration > 0.0 {
            law.strain_energy(&Station::new(k.xi_in_span), k.penetration)
        } else {
            0.0
        };
        let kinetic = {
            let v = [z[2], z[3]];
            let mut e = 0.0;
            for p in 0..plates {
                for q in 0..plates {
                    e += 0.5 * v[p] * mass[p][q] * v[q];
                }
            }
            e
        };
        let closed = close_contact(&law, dashpot, guides, segments, f, o, solves);
        let c = &mut contacts[closed.0];
        c.tau[1] = tau;
        c.segments.end = segments.len();
        c.rebound_velocity = -k.penetration_rate;
        c.kinetic_energy_after = kinetic;
        c.ended = ended;
        c.released_strain_energy = released;
        c.max_skip_force = closed.1;
        c.max_penetration = closed.2;
        c.pieces = closed.3;
        k.penetration
    };

    start_contact(first_face, tau, &z, &span_of(&next_crossing), &mut contacts, &mut open, 0)?;
    let mut a = integrator.node_acceleration(tau, &z, &active, &span_of(&next_crossing));
    integrator.record_nodes(&mut open, &z, tau, &span_of(&next_crossing));

    let check_same_span =
        |active: &[bool; 4], spans: &[i64; 2], tau: f64| -> Result<[bool; 2], SustainedError> {
            let mut adjacent = [false; 2];
            if plates < 2 {
                return Ok(adjacent);
            }
            for (g, guide) in [Guide::A, Guide::B].into_iter().enumerate() {
                if active[g] && active[2 + g] {
                    let difference = (spans[0] - spans[1]).abs();
                    if difference == 0 {
                        return Err(SustainedError::TwoPlatesOnOneSpan {
                            guide: guide.name().to_string(),
                            span: spans[0],
                            height_m: height_of(tau),
                        });
                    }
                    adjacent[g] = difference == 1;
                }
            }
            Ok(adjacent)
        };

    loop {
        if !z.iter().all(|v| v.is_finite()) {
            return Err(SustainedError::NonFinite { what: "skip state".to_string() });
        }
        let any_active = active.iter().any(|&x| x);
        if !any_active {
            if !progress((tau / tau_distance).min(1.0)) {
                return Err(SustainedError::Cancelled);
            }
            if tau >= tau_distance {
                break;
            }
            // Free flight: the earliest start of any face, exactly.
            let mut best: Option<(f64, usize)> = None;
            for f in 0..2 * plates {
                let limit = best.map_or(tau_distance, |b| b.0);
                if let Some(t) = guides.free_flight_start(FACES[f], &z, tau, limit, armed[f]) {
                    if best.is_none_or(|b| t < b.0) {
                        best = Some((t, f));
                    }
                }
            }
            // A start at the distance itself would be a contact of no length: the run ends.
            let best = best.filter(|b| b.0 < tau_distance);
            let until = best.map_or(tau_distance, |b| b.0);
            let mut end = z;
            end[0] += z[2] * (until - tau);
            end[1] += z[3] * (until - tau);
            segments.push(Segment {
                tau: [tau, until],
                y: [[z[0], z[1]], [end[0], end[1]]],
                v: [[z[2], z[3]], [z[2], z[3]]],
                a: [[0.0; 2]; 2],
                span: span_of(&next_crossing),
                active,
                path: None,
            });
            tau = until;
            z = end;
            for (j, crossing) in next_crossing.iter_mut().enumerate() {
                let xi = guides.xi(j, tau);
                *crossing = (*crossing).max(floor_to_i64(xi) + 1);
            }
            for f in 0..2 * plates {
                if !armed[f] {
                    let j = FACES[f].plate.index();
                    let k = guides.kinematics(FACES[f], z[j], z[2 + j], tau, None);
                    if k.penetration <= 0.0 {
                        armed[f] = true;
                    }
                }
            }
            match best {
                None => break,
                Some((_, f)) => {
                    // A start exactly at a bunton: the contact proceeds on the span above.
                    let j = FACES[f].plate.index();
                    let xi = guides.xi(j, tau);
                    if (xi - xi.round()).abs() <= 1e-12 * xi.abs().max(1.0) {
                        next_crossing[j] = xi.round() as i64 + 1;
                    }
                    active[f] = true;
                    armed[f] = false;
                    let spans = span_of(&next_crossing);
                    adjacent_now = count_adjacent(
                        adjacent_now,
                        check_same_span(&active, &spans, tau)?,
                        &mut adjacent_overlaps,
                    );
                    start_contact(f, tau, &z, &spans, &mut contacts, &mut open, segments.len())?;
                    a = integrator.node_acceleration(tau, &z, &active, &spans);
                    integrator.record_nodes(&mut open, &z, tau, &spans);
                    h = fresh_step;
                }
            }
            continue;
        }

        // In contact. At the hoisting distance the run ends, in contact or not: the contacts
        // still open are closed there as not ended (the run covers exactly the distance asked
        // for; following them on would let a plate striking meanwhile start a contact of its
        // own, and so on — for the rigid skip, whose contacts overlap most of the time, that
        // went on for up to 200 spans more).
        if tau >= tau_distance {
            let spans = span_of(&next_crossing);
            for (f, face_active) in active.iter_mut().enumerate().take(2 * plates) {
                if *face_active {
                    end_contact(
                        f,
                        false,
                        &z,
                        tau,
                        &spans,
                        &mut contacts,
                        &mut open,
                        &segments,
                        &mut integrator.solves,
                    );
                    *face_active = false;
                }
            }
            break;
        }
        attempted += 1;
        if attempted > settings.max_steps {
            return Err(SustainedError::TooManySteps {
                max_steps: settings.max_steps,
                height_m: height_of(tau),
            });
        }
        if integrator.work > work_budget {
            return Err(SustainedError::WorkBudgetExceeded { budget: work_budget, height_m: height_of(tau) });
        }
        if attempted.is_multiple_of(1024) && !progress((tau / tau_distance).min(1.0)) {
            return Err(SustainedError::Cancelled);
        }
        for o in open.iter().flatten() {
            let c = &contacts[o.contact];
            if tau - c.tau[0] > max_contact_tau {
                return Err(SustainedError::ContactDidNotEnd {
                    max_spans: settings.max_contact_spans,
                    start_height_m: height_of(c.tau[0]),
                });
            }
        }
        // The next bunton crossing of a plate in contact.
        let mut crossing: Option<(f64, usize)> = None;
        for j in 0..plates {
            if active[2 * j] || active[2 * j + 1] {
                let t = guides.tau_at_level(j, next_crossing[j]);
                if crossing.is_none_or(|c| t < c.0) {
                    crossing = Some((t, j));
                }
            }
        }
        let spans = span_of(&next_crossing);
        let velocity_scale = open.iter().flatten().map(|o| o.velocity_scale).fold(1e-300, f64::max);
        let displacement_scale = velocity_scale * period_scale;
        if let Some((t, j)) = crossing {
            if t - tau <= 1e-13 * tau.abs().max(1.0) {
                next_crossing[j] += 1;
                let spans = span_of(&next_crossing);
                adjacent_now = count_adjacent(
                    adjacent_now,
                    check_same_span(&active, &spans, tau)?,
                    &mut adjacent_overlaps,
                );
                for o in open.iter_mut().flatten() {
                    let c = &contacts[o.contact];
                    if c.face.plate.index() == j {
                        o.pieces.push(OpenPiece::new(spans[j], segments.len()));
                    }
                }
                a = integrator.node_acceleration(tau, &z, &active, &spans);
                integrator.record_nodes(&mut open, &z, tau, &spans);
                continue;
            }
        }
        // A Taylor step, where there is one, takes the length its series bear (`h` is then
        // not carried from step to step).
        let tolerances = (tolerance * displacement_scale, tolerance * velocity_scale);
        let taylor_step = match integrator.expand(tau, &z, a, &active, &spans, tolerances) {
            Some(bound) => {
                h = bound;
                true
            }
            None => false,
        };
        let mut length = h;
        let mut landing = None;
        if let Some((t, j)) = crossing {
            if tau + length >= t {
                length = t - tau;
                landing = Some(j);
            }
        }
        let mut reaches_distance = false;
        if tau + length >= tau_distance {
            length = tau_distance - tau;
            landing = None;
            reaches_distance = true;
        }
        let (mut end, mut end_a, error) = integrator.advance(tau, &z, a, length, &active, &spans);
        let mut norm = 0.0f64;
        for j in 0..plates {
            norm = norm.max(error[j].abs() / (tolerance * displacement_scale));
            norm = norm.max(error[2 + j].abs() / (tolerance * velocity_scale));
        }
        // The single-event engine's controller (both pairs' estimates scale like h⁵; its safety
        // factor 0.85 rejects fewer steps than Hairer's 0.9 as a plate rides towards a bunton).
        let proposal =
            || if norm.is_finite() { (STEP_SAFETY * inverse_fifth_root(norm)).clamp(0.2, 5.0) } else { 0.2 };
        // (A Taylor step is never rejected here: it is 0.8 of its bound (`taylor`'s safety), where
        // its last term is at most 0.8¹³ of the tolerance. Were it rejected, the next expansion
        // would set the same bound again; with a safety factor of 1 the bound's own rounding
        // does that — BENCHMARKS.md, eighteenth session.)
        if !norm.is_finite() || norm > 1.0 {
            effort.rejected_steps += 1;
            h = length * proposal().min(1.0);
            continue;
        }
        // Events inside the step: a face leaving or a face arriving.
        // The step as taken, checked in place: the run's last segment (replaced below if an
        // event shortens the step, dropped if it takes none of it).
        segments.push(Segment {
            tau: [tau, tau + length],
            y: [[z[0], z[1]], [end[0], end[1]]],
            v: [[z[2], z[3]], [end[2], end[3]]],
            a: [a, end_a],
            span: spans,
            active,
            path: None,
        });
        let pushed = segments.last_mut().expect("the step just pushed");
        integrator.write_path(tau, length, &mut pushed.path);
        let candidate = segments.last().expect("the step just pushed");
        let end_forces = integrator.last_forces;
        let mut event: Option<(f64, usize)> = None;
        // Which faces could start or end a contact within the step. A face whose penetration
        // at the start is farther from 0 than its plate can move along the step (the bound of
        // the step's polynomial, `Segment::excursion_bound`) plus what its guide's face can drift
        // (misalignment) cannot change sign at any checked point, so its checks are skipped:
        // the same events as checking it, without interpolating the plates (most steps, whose
        // faces are deep in contact or well clear).
        let excursion: [f64; 2] =
            std::array::from_fn(|j| if j < plates { candidate.excursion_bound(j) } else { 0.0 });
        let mut checked_faces = [false; 4];
        for (f, checked) in checked_faces.iter_mut().enumerate().take(2 * plates) {
            let undamped_contact = active[f] && dashpot == 0.0;
            let clear = !active[f] && armed[f];
            // A face not yet clear of its guide since its contact (not armed): whether it comes
            // clear within the step, and then strikes again before the step's end.
            let unarmed = !active[f] && !armed[f];
            if !(undamped_contact || clear || unarmed) {
                // A damped contact's single check is its end force, which costs nothing.
                *checked = active[f];
                continue;
            }
            let face = FACES[f];
            let j = face.plate.index();
            let span = if active[f] { Some(spans[j]) } else { None };
            let start = guides.kinematics(face, z[j], 0.0, tau, span);
            let last_span = if active[f] { spans[j] } else { floor_to_i64(guides.xi(j, tau + length)) };
            let drift = shaft.slope_bound(face.guide, start.span, last_span) * v_bar * length;
            let reach = excursion[j] + drift;
            let slack = 1e-9
                * (z[j].abs()
                    + reach
                    + clearance[usize::from(face.guide == Guide::B)]
                    + start.penetration.abs());
            *checked = if undamped_contact || unarmed {
                start.penetration - reach <= slack
            } else {
                start.penetration + reach >= -slack
            };
        }
        // The checked points (start, quarter steps, end) and the plates' positions there,
        // interpolated once for every face.
        let checked_tau: [f64; 5] =
            std::array::from_fn(|q| if q == 0 { tau } else { tau + 0.25 * q as f64 * length });
        let any_checked = checked_faces.iter().any(|&c| c);
        let quarters = if any_checked {
            candidate.positions_at_each([checked_tau[1], checked_tau[2], checked_tau[3]])
        } else {
            [[f64::NAN; 2]; 3]
        };
        let checked_y: [[f64; 2]; 5] = std::array::from_fn(|q| match q {
            0 => [z[0], z[1]],
            4 => [end[0], end[1]],
            _ => quarters[q - 1],
        });
        for f in 0..2 * plates {
            if !checked_faces[f] {
                continue;
            }
            let face = FACES[f];
            let j = face.plate.index();
            // The penetration at checked point `q` (the event function of an undamped contact
            // and of a face not in contact; no velocity needed).
            let checked_penetration = |q: usize| {
                let span = if active[f] { Some(spans[j]) } else { None };
                guides.kinematics(face, checked_y[q][j], 0.0, checked_tau[q], span).penetration
            };
            let event_value = |t: f64, integrator: &mut Integrator<'_>| -> f64 {
                let span = if active[f] { Some(spans[j]) } else { None };
                if !(active[f] && dashpot > 0.0) {
                    // δ: the plate's position alone.
                    return guides.kinematics(face, candidate.position_at(j, t), 0.0, t, span).penetration;
                }
                // A damped contact's end: F̄ = T̄ + 2ζ·δ' reaches 0.
                let (y, v) = candidate.state_at(t);
                let k = guides.kinematics(face, y[j], v[j], t, span);
                let mut hint = integrator.hints[f];
                let (state, _) = integrator.law.solve_counted::<false>(
                    &Station::new(k.xi_in_span),
                    k.penetration,
                    &mut hint,
                    Stop::Tension(TENSION_TOLERANCE),
                );
                integrator.solves += 1;
                state.skip_force + dashpot * k.penetration_rate
            };
            if active[f] {
                // The end: the event function (δ, or F̄ with a dashpot) reaches 0.
                let at_end = if dashpot > 0.0 { end_forces[f] } else { checked_penetration(4) };
                let mut previous = (tau, f64::INFINITY);
                let mut found = None;
                let checks: &[usize] = if dashpot > 0.0 { &[4] } else { &[1, 2, 3, 4] };
                for &q in checks {
                    let t = checked_tau[q];
                    let value = if q == 4 { at_end } else { checked_penetration(q) };
                    if value <= 0.0 {
                        found = Some((previous, (t, value)));
                        break;
                    }
                    previous = (t, value);
                }
                // The first bracket of the contact's end on the step's own polynomial, between
                // the checked points (undamped: δ is a polynomial along the step). A bracket is
                // kept only if the step's own interpolant agrees on both sides: never at the
                // instant a contact has just begun at δ = 0.
                let polynomial_end = |integrator: &mut Integrator<'_>| {
                    let mut bracket = None;
                    let mut accept = |ta: f64, tb: f64| {
                        let (fa, fb) = (event_value(ta, integrator), event_value(tb, integrator));
                        let agrees = fa > 0.0 && fb <= 0.0;
                        if agrees {
                            bracket = Some(((ta, fa), (tb, fb)));
                        }
                        agrees
                    };
                    guides.hidden_bracket(
                        face,
                        candidate,
                        Sought { span: Some(spans[j]), ending: true, from: 0.0 },
                        &mut accept,
                    );
                    bracket
                };
                // Between the checked points: a contact that lets go and strikes again.
                if found.is_none() && dashpot == 0.0 {
                    found = polynomial_end(&mut integrator);
                }
                if let Some(((ta, fa), (tb, fb))) = found {
                    let mut bracket = ((ta, fa), (tb, fb));
                    if !fa.is_finite() {
                        bracket.0 .1 = event_value(ta, &mut integrator);
                        // A contact that has just begun at δ = 0 (a grazing touch, δ' ≥ 0 small)
                        // ends at the next root, which may lie before the first checked point.
                        if bracket.0 .1 <= 0.0 && dashpot == 0.0 {
                            if let Some(later) = polynomial_end(&mut integrator).filter(|b| b.1 .0 <= tb) {
                                bracket = later;
                            }
                        }
                    }
                    let ((ta, fa), (tb, fb)) = bracket;
                    let t = if fa <= 0.0 {
                        ta
                    } else {
                        root(ta, fa, tb, fb, 1e-15 * tb.abs().max(1.0), |t| event_value(t, &mut integrator))
                    };
                    if event.is_none_or(|e| t < e.0) {
                        event = Some((t, f));
                    }
                }
            } else {
                // Where the face can strike: from the step's start if it is clear of its guide
                // (armed), else from where it comes clear within the step, if it does (a face
                // left at its contact's end with δ > 0 — a damped release, or the end's rounding —
                // can come clear and strike again within one step: the re-strike is an event like
                // any other; the step is not cut where it comes clear).
                //
                // The first crossing of δ after `from` (τ and δ there) within the step, towards
                // > 0 (`rising`: a strike) or ≤ 0 (coming clear): at the checked points first,
                // else between them on the step's polynomial; located by regula falsi unless δ
                // is already across at the bracket's start.
                let crossing = |from: (f64, f64), rising: bool, integrator: &mut Integrator<'_>| {
                    let across = |value: f64| if rising { value > 0.0 } else { value <= 0.0 };
                    let before = |value: f64| if rising { value < 0.0 } else { value > 0.0 };
                    let mut previous = from;
                    let mut bracket = None;
                    for (q, &t) in checked_tau.iter().enumerate().skip(1) {
                        if t <= from.0 {
                            continue;
                        }
                        let value = checked_penetration(q);
                        if across(value) {
                            bracket = Some((previous, (t, value)));
                            break;
                        }
                        previous = (t, value);
                    }
                    if bracket.is_none() {
                        let mut accept = |ta: f64, tb: f64| {
                            let (fa, fb) = (event_value(ta, integrator), event_value(tb, integrator));
                            let agrees = before(fa) && across(fb);
                            if agrees {
                                bracket = Some(((ta, fa), (tb, fb)));
                            }
                            agrees
                        };
                        let from_fraction = ((from.0 - tau) / length).clamp(0.0, 1.0);
                        guides.hidden_bracket(
                            face,
                            candidate,
                            Sought { span: None, ending: !rising, from: from_fraction },
                            &mut accept,
                        );
                    }
                    bracket.map(|((ta, fa), (tb, fb))| {
                        if before(fa) {
                            root(ta, fa, tb, fb, 1e-15 * tb.abs().max(1.0), |t| event_value(t, integrator))
                        } else {
                            ta
                        }
                    })
                };
                let from = if armed[f] {
                    Some((tau, checked_penetration(0)))
                } else {
                    // Just below 0 where it comes clear: a strike must rise after it (a value of
                    // 0 would read as a strike at once).
                    crossing((tau, checked_penetration(0)), false, &mut integrator)
                        .map(|clear| (clear, -f64::MIN_POSITIVE))
                };
                // (A step ends at the run's distance at the latest, so every start found here
                // is within the run.)
                if let Some(start) = from.and_then(|from| crossing(from, true, &mut integrator)) {
                    if event.is_none_or(|e| start < e.0) {
                        event = Some((start, f));
                    }
                }
            }
        }
        let mut step_length = length;
        if let Some((t_event, _)) = event {
            let event_length = (t_event - tau).max(0.0);
            if event_length < length {
                step_length = event_length;
                landing = None;
                if event_length > 0.0 {
                    let (e, ea, _) = integrator.advance(tau, &z, a, event_length, &active, &spans);
                    end = e;
                    end_a = ea;
                } else {
                    end = z;
                    end_a = a;
                }
            }
        }
        effort.steps += 1;
        effort.error_estimate += norm * tolerance;
        // Landing on a bunton crossing or on the distance, the step ends there to the bit.
        let end_tau = if let Some(j) = landing {
            guides.tau_at_level(j, next_crossing[j])
        } else if reaches_distance && step_length == length {
            tau_distance
        } else {
            tau + step_length
        };
        if step_length > 0.0 {
            let taken = segments.last_mut().expect("the step pushed");
            if step_length == length {
                // The step as checked (its end to the bit where it lands).
                taken.tau[1] = end_tau;
            } else {
                taken.tau[1] = end_tau;
                taken.y[1] = [end[0], end[1]];
                taken.v[1] = [end[2], end[3]];
                taken.a[1] = end_a;
                integrator.write_path(tau, end_tau - tau, &mut taken.path);
            }
            if adjacent_now.iter().any(|&x| x) {
                adjacent_overlap_tau += end_tau - tau;
            }
            // The step's end is a node of the open contacts.
            integrator.record_nodes(&mut open, &end, end_tau, &spans);
        } else {
            segments.pop();
        }
        tau = end_tau;
        // Plates clear of both guides: their span follows their position.
        for j in 0..plates {
            if !(active[2 * j] || active[2 * j + 1]) {
                let xi = guides.xi(j, tau);
                next_crossing[j] = next_crossing[j].max(floor_to_i64(xi) + 1);
            }
        }
        z = end;
        a = end_a;
        // (After a Taylor step `h` stays its bound: the next step's series set their own.)
        h = if event.is_some() || taylor_step { h } else { length * proposal() };
        if let Some(j) = landing {
            next_crossing[j] += 1;
            let spans = span_of(&next_crossing);
            adjacent_now =
                count_adjacent(adjacent_now, check_same_span(&active, &spans, tau)?, &mut adjacent_overlaps);
            for o in open.iter_mut().flatten() {
                if contacts[o.contact].face.plate.index() == j {
                    o.pieces.push(OpenPiece::new(spans[j], segments.len()));
                }
            }
            a = integrator.node_acceleration(tau, &z, &active, &spans);
            integrator.record_nodes(&mut open, &z, tau, &spans);
        }
        // Arm the faces that have come clear of their guides.
        for f in 0..2 * plates {
            if !active[f] && !armed[f] {
                let j = FACES[f].plate.index();
                let k = guides.kinematics(FACES[f], z[j], z[2 + j], tau, None);
                if k.penetration <= 0.0 {
                    armed[f] = true;
                }
            }
        }
        if let Some((_, f)) = event {
            let spans = span_of(&next_crossing);
            if active[f] {
                // The contact ends.
                let penetration = end_contact(
                    f,
                    true,
                    &z,
                    tau,
                    &spans,
                    &mut contacts,
                    &mut open,
                    &segments,
                    &mut integrator.solves,
                );
                active[f] = false;
                armed[f] = penetration <= 0.0;
                adjacent_now = count_adjacent(
                    adjacent_now,
                    check_same_span(&active, &spans, tau)?,
                    &mut adjacent_overlaps,
                );
                if !progress((tau / tau_distance).min(1.0)) {
                    return Err(SustainedError::Cancelled);
                }
            } else {
                active[f] = true;
                armed[f] = false;
                adjacent_now = count_adjacent(
                    adjacent_now,
                    check_same_span(&active, &spans, tau)?,
                    &mut adjacent_overlaps,
                );
                start_contact(f, tau, &z, &spans, &mut contacts, &mut open, segments.len())?;
            }
            a = integrator.node_acceleration(tau, &z, &active, &spans);
            integrator.record_nodes(&mut open, &z, tau, &spans);
        }
    }
    let method = if dashpot > 0.0 {
        "dormand_prince_5_4"
    } else if integrator.expander.is_some() {
        taylor::METHOD
    } else {
        "rkn6_4"
    };
    // Done: the caller sees the whole distance covered (a cancellation now changes nothing).
    let _ = progress(1.0);
    effort.force_solves = integrator.solves;
    effort.work = integrator.work;
    Ok(Run {
        law,
        shaft,
        plates,
        mobility,
        mass,
        v_bar,
        xi0,
        clearance,
        dashpot,
        tau_distance,
        segments,
        contacts,
        adjacent_overlaps,
        adjacent_overlap_tau,
        effort,
        method,
    })
}

/// The maxima of a closing contact, located between its nodes (see [`maxima`]): (contact
/// index, skip force, penetration, pieces). Each span's piece is searched on its own (the
/// force law has a kink at a bunton); the contact's skip force and penetration are the
/// largest of its pieces'.
fn close_contact(
    law: &ForceLaw,
    dashpot: f64,
    guides: Guides<'_>,
    segments: &[Segment],
    f: usize,
    open: Open,
    solves: &mut usize,
) -> (usize, Maximum, Maximum, Vec<SpanPiece>) {
    let face = FACES[f];
    let j = face.plate.index();
    let mut skip_force = Maximum { value: f64::NEG_INFINITY, tau: 0.0 };
    let mut penetration = skip_force;
    let mut pieces = Vec::with_capacity(open.pieces.len());
    for (i, p) in open.pieces.iter().enumerate() {
        let to = open.pieces.get(i + 1).map_or(segments.len(), |n| n.segments_from);
        let span = p.span;
        let kinematics =
            move |tau: f64, y: [f64; 2], v: [f64; 2]| guides.kinematics(face, y[j], v[j], tau, Some(span));
        // A piece's nodes are its segments' ends; a contact that ended (or crossed) at the
        // instant a piece began has a piece of one node and no segment.
        debug_assert_eq!(p.nodes.len(), to - p.segments_from + 1, "a node at each segment's end");
        let count = p.nodes.len().min(to - p.segments_from + 1);
        if count == 0 {
            continue;
        }
        let piece = maxima::Piece {
            nodes: &p.nodes[..count],
            segments: &segments[p.segments_from..p.segments_from + count - 1],
            kinematics: &kinematics,
            law,
            dashpot,
            v_bar: guides.v_bar,
        };
        let found = piece.maxima(solves);
        for (best, quantity) in [(&mut skip_force, maxima::FORCE), (&mut penetration, maxima::PENETRATION)] {
            if found[quantity].value > best.value {
                *best = found[quantity];
            }
        }
        pieces.push(SpanPiece {
            span,
            bunton_below: found[maxima::BUNTON_BELOW],
            bunton_above: found[maxima::BUNTON_ABOVE],
            bending_moment: found[maxima::BENDING_MOMENT],
        });
    }
    let start = segments.get(open.pieces.first().map_or(0, |p| p.segments_from)).map_or(0.0, |s| s.tau[0]);
    for best in [&mut skip_force, &mut penetration] {
        if !best.value.is_finite() {
            *best = Maximum { value: 0.0, tau: start };
        }
    }
    (open.contact, skip_force, penetration, pieces)
}

/// What [`Guides::hidden_bracket`] looks for along a step.
#[derive(Clone, Copy)]
struct Sought {
    /// The span of a face in contact (fixed along its step), or `None` to follow the plate's
    /// position.
    span: Option<i64>,
    /// A contact letting go (the penetration becomes ≤ 0) rather than one starting.
    ending: bool,
    /// The fraction of the step the search begins at.
    from: f64,
}

impl Guides<'_> {
    /// The first bracket `[τ_a, τ_b]` that `accept` takes in which the penetration of `face` along
    /// `segment` becomes positive (`sought.ending`: becomes ≤ 0, a contact letting go) between
    /// the points the step's checks looked at: the Bernstein search of [`super::bernstein`] on
    /// the penetration, the plate's path (polynomial) less the clearance and the guide face's
    /// offset (linear on each span: the step is cut where the plate crosses a bunton).
    fn hidden_bracket(
        &self,
        face: Face,
        segment: &Segment,
        sought: Sought,
        accept: &mut impl FnMut(f64, f64) -> bool,
    ) -> Option<(f64, f64)> {
        let j = face.plate.index();
        let h = segment.tau[1] - segment.tau[0];
        if h <= 0.0 {
            return None;
        }
        // The plate's path on the step in the Bernstein basis: its own polynomial (a Taylor
        // step's), or the quintic Hermite of its ends.
        match &segment.path {
            Some(paths) => {
                const WEIGHTS: [[f64; taylor::ORDER + 1]; taylor::ORDER + 1] =
                    super::bernstein::power_to_bernstein();
                let position = super::bernstein::from_power(&paths[j], &WEIGHTS);
                self.bracket_on(face, segment, sought, position, accept)
            }
            None => {
                let position = super::bernstein::quintic_hermite(
                    segment.y[0][j],
                    h * segment.v[0][j],
                    h * h * segment.a[0][j],
                    segment.y[1][j],
                    h * segment.v[1][j],
                    h * h * segment.a[1][j],
                );
                self.bracket_on(face, segment, sought, position, accept)
            }
        }
    }

    /// [`Guides::hidden_bracket`] given the plate's path on the step, `position`, in the
    /// Bernstein basis of degree `M − 1`.
    fn bracket_on<const M: usize>(
        &self,
        face: Face,
        segment: &Segment,
        sought: Sought,
        position: [f64; M],
        accept: &mut impl FnMut(f64, f64) -> bool,
    ) -> Option<(f64, f64)> {
        let Sought { span, ending, from: start } = sought;
        let j = face.plate.index();
        let h = segment.tau[1] - segment.tau[0];
        let xi_at = |s: f64| self.xi(j, segment.tau[0] + s * h);
        // The pieces from `start`: cut at the plate's bunton crossing (a face not in contact).
        let first_span = span.unwrap_or_else(|| floor_to_i64(xi_at(0.0)));
        let crossing = if span.is_none() {
            Some(((first_span + 1) as f64 - xi_at(0.0)) / (self.v_bar * h)).filter(|&c| c > 0.0 && c < 1.0)
        } else {
            None
        };
        let cuts_buffer = [start, crossing.unwrap_or(1.0).max(start), 1.0];
        let cuts = &cuts_buffer[..if crossing.is_some() { 3 } else { 2 }];
        let (sign, c) = match face.guide {
            Guide::A => (1.0, self.clearance[0]),
            Guide::B => (-1.0, self.clearance[1]),
        };
        for (piece, window) in cuts.windows(2).enumerate() {
            let (from, to) = (window[0], window[1]);
            if to <= from {
                continue;
            }
            // The position on [from, to]: [0, to], then its part from `from`.
            let upto = if to < 1.0 { super::bernstein::split(&position, to).0 } else { position };
            let on_piece = if from > 0.0 { super::bernstein::split(&upto, from / to).1 } else { upto };
            let piece_span = first_span + piece as i64;
            let (e_from, _) = self.shaft.on_span(face.guide, piece_span, xi_at(from));
            let (e_to, _) = self.shaft.on_span(face.guide, piece_span, xi_at(to));
            let penetration: [f64; M] = std::array::from_fn(|k| {
                let offset = e_from + (e_to - e_from) * (k as f64 / (M - 1) as f64);
                let value = sign * (on_piece[k] - offset) - c;
                if ending {
                    -value
                } else {
                    value
                }
            });
            let at = |s: f64| segment.tau[0] + (from + s * (to - from)) * h;
            if let Some((a, b)) =
                super::bernstein::first_positive(&penetration, &mut |a, b| accept(at(a), at(b)))
            {
                return Some((at(a), at(b)));
            }
        }
        None
    }

    /// The first `τ` in `(tau, limit]` at which `face` starts a contact in free flight from
    /// state `z`, exactly (penetration is piecewise linear in τ between bunton crossings).
    fn free_flight_start(&self, face: Face, z: &State, tau: f64, limit: f64, armed: bool) -> Option<f64> {
        let j = face.plate.index();
        let (y0, v) = (z[j], z[2 + j]);
        let position = |t: f64| y0 + v * (t - tau);
        let mut armed = armed;
        let mut ta = tau;
        let mut span = floor_to_i64(self.xi(j, tau));
        loop {
            let tb = self.tau_at_level(j, span + 1);
            let tb = tb.min(limit).max(ta);
            let pa = self.kinematics(face, position(ta), v, ta, Some(span));
            let pb = self.kinematics(face, position(tb), v, tb, Some(span));
            let (da, db) = (pa.penetration, pb.penetration);
            if !armed {
                if db <= 0.0 {
                    armed = true;
                }
            } else if da > 0.0 && pa.penetration_rate > 0.0 {
                return Some(ta);
            } else if db > 0.0 {
                let t = if da >= 0.0 { ta } else { ta + (-da) / (db - da) * (tb - ta) };
                return Some(t.clamp(ta, tb).max(tau));
            }
            if tb >= limit {
                return None;
            }
            ta = tb;
            span += 1;
        }
    }
}
