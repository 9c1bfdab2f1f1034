//! Sustained slamming: the checks of sustained.md §5 that need no reference values — one plate
//! equals the corner, momentum in free flight, the energy identity over every contact, mirror
//! symmetry, convergence in tolerance, determinism.

mod sustained_support;

use serde_json::json;
use shaftslam::engine::compliance::Station;
use shaftslam::sustained::run::{run, Run};
use shaftslam::sustained::sides::FACES;
use shaftslam::sustained::simulate;
use sustained_support::{close, datum_json, normalised};

#[test]
fn rigid_skip_with_one_plate_in_contact_is_the_corner() {
    // Until the bottom plate touches, the top plate of the rigid skip obeys m_e·ÿ = −T
    // (thesis eq. 2.6): its motion is the corner model's.
    let rigid = run(&normalised(datum_json("rigid_skip", 0.3, 0.015, 3.0)), &|_| true).unwrap();
    let corner = run(&normalised(datum_json("corner", 0.3, 0.015, 3.0)), &|_| true).unwrap();
    let second = rigid.contacts[1].tau[0];
    assert_eq!(rigid.contacts[1].face.plate.name(), "bottom", "the bottom plate touches second");
    let displacement_scale = rigid.contacts[0].max_penetration.value;
    let velocity_scale = rigid.contacts[0].impact_velocity;
    let mut compared = 0;
    for i in 0..=400 {
        let tau = second * i as f64 / 400.0;
        let (y_rigid, v_rigid) = rigid.state_at(tau);
        let (y_corner, v_corner) = corner.state_at(tau);
        // Both integrate the same equation to 1e-10 per step; their steps differ (the rigid
        // skip's error control also sees the bottom plate), hence 1e-7 of the scale.
        close(&format!("top position at τ = {tau}"), y_rigid[0], y_corner[0], 0.0, 1e-7 * displacement_scale);
        close(&format!("top velocity at τ = {tau}"), v_rigid[0], v_corner[0], 0.0, 1e-7 * velocity_scale);
        compared += 1;
    }
    assert_eq!(compared, 401);
    // And the corner's first contact ends after the bottom plate has touched, so the two differ
    // from there on (the comparison above is not vacuous).
    assert!(corner.contacts[0].tau[1] > second);
}

#[test]
fn free_flight_conserves_momentum_exactly() {
    let mut document = datum_json("rigid_skip", 0.3, 0.015, 20.0);
    document["misalignment"] = json!({ "rms_m": 0.002, "seed": 3 });
    let run = run(&normalised(document), &|_| true).unwrap();
    let (m, i_g, l1, l2) = (20000.0, 2.5e5, 6.0, 6.0);
    let mut flights = 0;
    for s in &run.segments {
        if s.active.iter().any(|&a| a) {
            continue;
        }
        flights += 1;
        // Plate velocities unchanged bit for bit, hence ḋ and θ̇, hence m·ḋ and I_G·θ̇.
        assert_eq!(s.v[0], s.v[1]);
        let momentum =
            |v: [f64; 2]| (m * (l2 * v[0] + l1 * v[1]) / (l1 + l2), i_g * (v[0] - v[1]) / (l1 + l2));
        assert_eq!(momentum(s.v[0]), momentum(s.v[1]));
        assert_eq!(s.a, [[0.0; 2]; 2]);
        for j in 0..2 {
            let straight = s.y[0][j] + s.v[0][j] * (s.tau[1] - s.tau[0]);
            assert_eq!(s.y[1][j], straight, "a straight line");
        }
    }
    assert!(flights >= 5, "{flights} free flights");
    // The state is continuous from segment to segment.
    for pair in run.segments.windows(2) {
        assert_eq!(pair[0].tau[1], pair[1].tau[0]);
        assert_eq!(pair[0].y[1], pair[1].y[0]);
        assert_eq!(pair[0].v[1], pair[1].v[0]);
    }
}

/// Five-point Gauss–Legendre on [−1, 1] (exact to degree 9).
const GAUSS: [(f64, f64); 5] = [
    (0.0, 0.568_888_888_888_888_9),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];

/// Strain energy `U(δ, ξ)` of the active faces of segment `s` at `tau` (plates at `y`).
fn stored(run: &Run, s: usize, tau: f64, y: [f64; 2], v: [f64; 2]) -> f64 {
    let segment = &run.segments[s];
    let mut energy = 0.0;
    for (f, face) in FACES.iter().enumerate() {
        if segment.active[f] {
            let j = face.plate.index();
            let k = run.kinematics(*face, y[j], v[j], tau, Some(segment.span[j]));
            energy += run.law.strain_energy(&Station::new(k.xi_in_span), k.penetration);
        }
    }
    energy
}

/// The power into the skip and the guides' strain energy at `tau` on segment `s`: the hoisting
/// power `Σ ∂U/∂τ` at fixed plate positions (the guide moving past the plates: along a
/// misaligned face it also moves them laterally) less the dashpot force's power on the plate,
/// `Σ 2ζδ'·ẏ_into` — its dissipation `2ζδ'²` plus the work the laterally moving face does
/// through it.
fn net_power(run: &Run, s: usize, tau: f64) -> f64 {
    let segment = &run.segments[s];
    let (y, v) = segment.state_at(tau);
    let d = 1e-6;
    let mut power = 0.0;
    for (f, face) in FACES.iter().enumerate() {
        if !segment.active[f] {
            continue;
        }
        let j = face.plate.index();
        let at = |t: f64| {
            let k = run.kinematics(*face, y[j], v[j], t, Some(segment.span[j]));
            run.law.strain_energy(&Station::new(k.xi_in_span), k.penetration)
        };
        // Central difference at fixed y: the plate held, the shaft hoisted past it.
        power += (at(tau + d) - at(tau - d)) / (2.0 * d);
        let k = run.kinematics(*face, y[j], v[j], tau, Some(segment.span[j]));
        let into_guide = match face.guide {
            shaftslam::sustained::Guide::A => v[j],
            shaftslam::sustained::Guide::B => -v[j],
        };
        power -= run.dashpot * k.penetration_rate * into_guide;
    }
    power
}

/// Over every contact of `run`: the change of kinetic energy plus the change of the strain
/// energy held in the active contacts (the other plate's included) equals the work of hoisting
/// less the dashpot's, with the energy a damped contact still held at its release counted as
/// dissipated. Returns the largest residual relative to the contact's energy scale.
fn energy_residuals(run: &Run) -> f64 {
    let mut worst = 0.0f64;
    for c in &run.contacts {
        let (mut residual, mut scale) = (0.0, 0.0f64);
        for s in c.segments.clone() {
            let segment = &run.segments[s];
            let (t0, t1) = (segment.tau[0], segment.tau[1]);
            let start = run.kinetic_energy(&segment.v[0]) + stored(run, s, t0, segment.y[0], segment.v[0]);
            let end = run.kinetic_energy(&segment.v[1]) + stored(run, s, t1, segment.y[1], segment.v[1]);
            let (middle, half) = (0.5 * (t0 + t1), 0.5 * (t1 - t0));
            let work: f64 = GAUSS.iter().map(|&(x, w)| w * half * net_power(run, s, middle + half * x)).sum();
            residual += end - start - work;
            scale = scale.max(start.abs()).max(end.abs()).max(work.abs());
        }
        let relative = residual.abs() / scale.max(1e-300);
        worst = worst.max(relative);
    }
    worst
}

#[test]
fn the_run_covers_its_distance_and_no_plate_passes_through_a_guide() {
    // The datum skip's contacts overlap most of the time, so at 100 spans two are still in
    // progress at the distance: the run ends there and cuts them (`ended` false). Everywhere
    // else a face that is not in contact is clear of its guide: a plate never crosses a guide
    // face unopposed, up to the run's last instant (engine 0.7.1 stopped starting contacts at
    // the distance while it followed the open ones to their ends, and the top plate ran 47 mm
    // into guide A with no force).
    let run = run(&normalised(datum_json("rigid_skip", 0.0, 0.01, 100.0)), &|_| true).unwrap();
    assert_eq!(run.tau_end(), run.tau_distance, "the run ends at its distance to the bit");
    let cut: Vec<_> = run.contacts.iter().filter(|c| !c.ended).collect();
    assert!(!cut.is_empty(), "the datum skip is in contact at 100 spans");
    for c in &run.contacts {
        assert_eq!(
            c.ended,
            c.tau[1] < run.tau_distance,
            "a contact is cut exactly when it lasts to the run's end"
        );
        assert!(c.tau[1] <= run.tau_distance);
    }
    assert!(faces_not_in_contact_are_clear(&run, "the datum skip") > 10_000);
    // Two runs in which a face left its guide with δ a rounding above 0 at the end (so not yet
    // clear, not armed) and struck again within one step: engine 0.8.1 did not look at such a
    // face inside a step, and the plate ran through the guide (2.2 m into B in the first, from
    // 16.7 m; 0.2 m in the second). Found by a review's random runs.
    let mut rebound = datum_json("rigid_skip", 0.0, 0.005, 10.0);
    rebound["physical"]["clearance_b_m"] = 0.003.into();
    rebound["physical"]["hoisting_speed_m_s"] = 5.0.into();
    rebound["physical"]["impact_velocity_m_s"] = 3.0.into();
    rebound["physical"]["skip"]["bottom_plate_below_cg_m"] = 3.5.into();
    let mut long_arm = datum_json("rigid_skip", 0.9, 0.01, 10.0);
    long_arm["physical"]["skip"]["top_plate_above_cg_m"] = 8.0.into();
    long_arm["physical"]["impact_position"] = 0.8103480522350838.into();
    for (what, document) in [("a slow rebound off B", rebound), ("p = 0.9, l_1 = 8 m", long_arm)] {
        let other = shaftslam::sustained::run::run(&normalised(document), &|_| true).unwrap();
        assert!(faces_not_in_contact_are_clear(&other, what) > 1_000, "{what}");
    }
}

/// Asserts that every face not in contact along a segment is clear of its guide (at nine
/// points a segment); returns how many points were looked at.
fn faces_not_in_contact_are_clear(run: &Run, what: &str) -> usize {
    let clearance = run.clearance[0].min(run.clearance[1]);
    let mut looked = 0;
    for (s, segment) in run.segments.iter().enumerate() {
        for q in 0..=8 {
            let tau = segment.tau[0] + (segment.tau[1] - segment.tau[0]) * q as f64 / 8.0;
            let (y, v) = segment.state_at(tau);
            for (f, face) in FACES.iter().enumerate().take(2 * run.plates) {
                if segment.active[f] {
                    continue;
                }
                let j = face.plate.index();
                let k = run.kinematics(*face, y[j], v[j], tau, None);
                // A start is the root on the first attempt's interpolant; the step retaken to
                // land on it ends in the integrator's own state, off by the local error
                // (tolerance 1e-8 of a displacement scale of ~0.3 m: nanometres). 1e-6 of the
                // free play (10 nm) allows that; the crossings this guards against are
                // millimetres.
                assert!(
                    k.penetration <= 1e-6 * clearance,
                    "{what}: segment {s}: {} plate {}% into guide {} with no contact",
                    face.plate.name(),
                    100.0 * k.penetration / clearance,
                    face.guide.name()
                );
                looked += 1;
            }
        }
    }
    looked
}

#[test]
fn every_sharing_of_a_bunton_by_two_plates_is_counted() {
    // Recount from the segments: on a guide, both plates in contact on adjacent spans. Each
    // stretch of it counts once, however it began (a contact starting, or a plate crossing a
    // bunton while in contact; engine 0.7.1 missed the latter: 23 of 80 here).
    let run = run(&normalised(datum_json("rigid_skip", 0.0, 0.01, 100.0)), &|_| true).unwrap();
    let face = |plate: &str, guide: &str| {
        FACES.iter().position(|f| f.plate.name() == plate && f.guide.name() == guide).unwrap()
    };
    let (mut before, mut count, mut length) = ([false; 2], 0, 0.0);
    for s in &run.segments {
        let now: [bool; 2] = std::array::from_fn(|g| {
            let guide = ["A", "B"][g];
            s.active[face("top", guide)]
                && s.active[face("bottom", guide)]
                && (s.span[0] - s.span[1]).abs() == 1
        });
        count += (0..2).filter(|&g| now[g] && !before[g]).count();
        if now.iter().any(|&x| x) {
            length += s.tau[1] - s.tau[0];
        }
        before = now;
    }
    assert!(count > 30, "the datum skip shares buntons often: {count}");
    assert_eq!(run.adjacent_overlaps, count);
    close("time shared", run.adjacent_overlap_tau, length, 1e-12, 0.0);
}

#[test]
fn energy_identity_holds_over_every_contact() {
    for (model, p, damping, misaligned) in [
        ("corner", 0.3, 0.0, false),
        ("rigid_skip", 0.3, 0.0, false),
        ("rigid_skip", 0.9, 0.0, true),
        ("rigid_skip", 0.6, 0.05, true),
        ("corner", 0.0, 0.1, true),
    ] {
        let mut document = datum_json(model, p, 0.01, 10.0);
        document["contact_damping_ratio"] = damping.into();
        if misaligned {
            document["misalignment"] = json!({ "rms_m": 0.002, "seed": 11 });
        }
        let run = run(&normalised(document), &|_| true).unwrap();
        assert!(run.contacts.len() > 10);
        let worst = energy_residuals(&run);
        assert!(worst <= 1e-6, "{model} p = {p} ζ = {damping} misaligned {misaligned}: residual {worst:e}");
        if damping > 0.0 {
            // With a dashpot the plate leaves where the force would pull, before δ = 0, and the
            // strain energy still held there is dissipated: the balance above counted it.
            assert!(run.contacts.iter().all(|c| c.released_strain_energy >= 0.0));
            assert!(run.contacts.iter().filter(|c| c.released_strain_energy > 0.0).count() > 5);
        }
    }
}

#[test]
fn swapping_the_guides_mirrors_every_result() {
    // Guides A and B swapped and y reversed: clearances exchanged, the misalignment tables
    // exchanged and negated, the bottom plate's start negated, the first impact on B.
    let mut document = datum_json("rigid_skip", 0.6, 0.012, 8.0);
    document["physical"]["clearance_b_m"] = 0.009.into();
    document["initial"] = json!({ "bottom_plate_offset_m": 0.003, "bottom_plate_velocity_m_s": -0.2 });
    let case = normalised(document.clone());
    let (lowest, highest) = case.bunton_levels();
    let levels = (highest - lowest + 1) as usize;
    let a: Vec<f64> = (0..levels).map(|i| 0.002 * ((i as f64) * 0.7).sin()).collect();
    let b: Vec<f64> = (0..levels).map(|i| -0.0015 * ((i as f64) * 1.3).cos()).collect();
    document["misalignment"] = json!({ "a_m": a, "b_m": b });
    document["history"] = json!({ "points": 300 });
    let mut mirror = document.clone();
    mirror["first_impact_guide"] = "B".into();
    mirror["physical"]["clearance_a_m"] = 0.009.into();
    mirror["physical"]["clearance_b_m"] = 0.012.into();
    mirror["initial"] = json!({ "bottom_plate_offset_m": -0.003, "bottom_plate_velocity_m_s": 0.2 });
    let negated = |v: &Vec<f64>| v.iter().map(|x| -x).collect::<Vec<f64>>();
    mirror["misalignment"] = json!({ "a_m": negated(&b), "b_m": negated(&a) });
    let original = simulate(&normalised(document), &|_| true).unwrap();
    let mirrored = simulate(&normalised(mirror), &|_| true).unwrap();
    let (c, m) = (&original.contacts, &mirrored.contacts);
    assert!(c.len() > 20);
    assert_eq!(c.len(), m.len());
    let swapped: Vec<String> =
        c.guide.iter().map(|g| if g == "A" { "B".into() } else { "A".into() }).collect();
    assert_eq!(m.guide, swapped);
    assert_eq!(m.plate, c.plate);
    // Every number exactly.
    for (name, x, y) in [
        ("start", &c.start_height_m, &m.start_height_m),
        ("end", &c.end_height_m, &m.end_height_m),
        ("impact", &c.impact_velocity_m_s, &m.impact_velocity_m_s),
        ("rebound", &c.rebound_velocity_m_s, &m.rebound_velocity_m_s),
        ("skip force", &c.max_skip_force_n, &m.max_skip_force_n),
        ("bunton force", &c.max_bunton_force_n, &m.max_bunton_force_n),
        ("moment", &c.max_bending_moment_n_m, &m.max_bending_moment_n_m),
        ("penetration", &c.max_penetration_m, &m.max_penetration_m),
        ("time", &c.contact_time_s, &m.contact_time_s),
    ] {
        assert_eq!(x, y, "{name}");
    }
    assert_eq!(c.bunton_level, m.bunton_level);
    assert_eq!(original.regime.kinetic_energy_j, mirrored.regime.kinetic_energy_j);
    let e = (&original.envelopes.buntons, &mirrored.envelopes.buntons);
    assert_eq!(e.0.guide_a_max_bunton_force_n, e.1.guide_b_max_bunton_force_n);
    assert_eq!(e.0.guide_b_max_bunton_force_n, e.1.guide_a_max_bunton_force_n);
    let (h, g) = (original.history.unwrap(), mirrored.history.unwrap());
    assert_eq!(h.d_m, negated(&g.d_m));
    assert_eq!(h.theta_rad.clone().unwrap(), negated(&g.theta_rad.clone().unwrap()));
    assert_eq!(h.top_force_a_n, g.top_force_b_n);
    assert_eq!(h.bottom_force_b_n, g.bottom_force_a_n);
    assert_eq!(h.top_gap_a_m, g.top_gap_b_m);
}

#[test]
fn results_converge_as_the_tolerance_shrinks() {
    let at = |tolerance: f64| {
        let mut document = datum_json("rigid_skip", 0.3, 0.015, 3.0);
        document["solver"] = json!({ "tolerance": tolerance });
        simulate(&normalised(document), &|_| true).unwrap().contacts
    };
    let reference = at(1e-13);
    let error = |contacts: &shaftslam::sustained::ContactTable| {
        (0..4)
            .map(|i| {
                let velocity =
                    (contacts.rebound_velocity_m_s[i] / reference.rebound_velocity_m_s[i] - 1.0).abs();
                let force = (contacts.max_bunton_force_n[i] / reference.max_bunton_force_n[i] - 1.0).abs();
                velocity.max(force)
            })
            .fold(0.0f64, f64::max)
    };
    // Two decades either side of the default (the errors scale with the tolerance, ~0.3×
    // it on these contacts: 1e-8 leaves ~1e-9 here).
    let default_tolerance = shaftslam::sustained::request::DEFAULT_SUSTAINED_TOLERANCE;
    let (loose, default, tight) = (
        error(&at(default_tolerance * 100.0)),
        error(&at(default_tolerance)),
        error(&at(default_tolerance / 100.0)),
    );
    assert!(loose > default && default > tight, "errors {loose:e} > {default:e} > {tight:e}");
    // Two decades below the 1e-6 the reference comparisons hold.
    assert!(default <= 1e-8, "the default tolerance's error {default:e}");
}

/// A Taylor step is never rejected by its own error check: it is 0.8 of its bound, where its
/// last term is at most 0.8¹³ of the tolerance, and a rejected one would be expanded again to
/// the same bound (the run would stop at its step limit). Over tolerances, compression, both
/// models and a misaligned shaft.
#[test]
fn a_taylor_step_is_never_rejected() {
    for model in ["rigid_skip", "corner"] {
        for p in [0.0, 0.9] {
            for misaligned in [false, true] {
                for tolerance in [1e-4, 1e-8, 1e-12] {
                    let mut document = datum_json(model, p, 0.01, 10.0);
                    document["solver"] = json!({ "tolerance": tolerance });
                    if misaligned {
                        document["misalignment"] = json!({ "rms_m": 0.002, "seed": 3 });
                    }
                    let case = format!("{model}, p = {p}, misaligned {misaligned}, tolerance {tolerance:e}");
                    let run =
                        run(&normalised(document), &|_| true).unwrap_or_else(|e| panic!("{case}: {e:?}"));
                    assert_eq!(run.method, "taylor_14", "{case}");
                    assert!(run.effort.steps > 0, "{case}");
                    assert_eq!(run.effort.rejected_steps, 0, "{case}: {:?}", run.effort);
                }
            }
        }
    }
}

#[test]
fn the_same_request_gives_bit_identical_results_on_any_thread() {
    let mut document = datum_json("rigid_skip", 0.6, 0.01, 15.0);
    document["misalignment"] = json!({ "rms_m": 0.003, "seed": 99 });
    document["contact_damping_ratio"] = 0.02.into();
    document["history"] = json!({ "points": 500 });
    let case = normalised(document);
    let here = serde_json::to_string(&simulate(&case, &|_| true).unwrap()).unwrap();
    let threads: Vec<_> = (0..3)
        .map(|_| {
            let case = case.clone();
            std::thread::spawn(move || serde_json::to_string(&simulate(&case, &|_| true).unwrap()).unwrap())
        })
        .collect();
    for t in threads {
        assert_eq!(t.join().unwrap(), here);
    }
}

/// Each contact's maxima (force, penetration, and per span the bunton forces and the bending
/// moment) are located between the nodes from their rates, with Brent's method where there
/// are none (a damped contact's force, the exact guide). Whatever the search, a reported
/// maximum must be the largest value along the computed path — no point of it, sampled
/// densely, is above it by more than the searches' own resolution (1e-9 relative; they stop at
/// a correction of 1e-8 of the value, their abscissa at 1e-9 of a window) — and it must be a
/// value the path takes (the load read back at the reported instant).
#[test]
fn every_reported_maximum_is_the_largest_value_along_the_path() {
    let mut cases = Vec::new();
    for (model, p, damping, misaligned, guide) in [
        ("rigid_skip", 0.3, 0.0, false, "secondary_stiffening"),
        ("rigid_skip", 0.9, 0.0, true, "secondary_stiffening"),
        ("rigid_skip", 0.6, 0.05, true, "secondary_stiffening"),
        ("corner", 0.3, 0.0, true, "linear"),
        ("corner", 0.0, 0.0, false, "secondary_stiffening"),
    ] {
        let mut document = datum_json(model, p, 0.01, 8.0);
        document["contact_damping_ratio"] = damping.into();
        document["guide_model"] = guide.into();
        if misaligned {
            document["misalignment"] = json!({ "rms_m": 0.002, "seed": 5 });
        }
        cases.push((format!("{model} p = {p} ζ = {damping} misaligned {misaligned} {guide}"), document));
    }
    // Two humps in one span, the higher inside a long step whose end nodes are both below the
    // other hump's best node: engine 0.8.1 searched the best node's hump alone and reported
    // contact 10's force 3 % low (75 946 N against 78 321 N sampled) and contact 141's bunton
    // force 2.6 % low. (And the corner's second contact above, whose piece below its first
    // bunton crossing has nodes all 0, was reported 0 there.) Found by a review's random runs.
    let mut slow = datum_json("rigid_skip", 0.3, 0.01, 8.0);
    slow["physical"]["hoisting_speed_m_s"] = 5.0.into();
    slow["physical"]["impact_velocity_m_s"] = 0.5.into();
    slow["physical"]["impact_position"] = 0.18981544637602343.into();
    cases.push(("two humps, a 5 m/s hoist".to_string(), slow));
    let mut slower = datum_json("rigid_skip", 0.0, 0.01, 8.0);
    slower["physical"]["hoisting_speed_m_s"] = 3.0.into();
    cases.push(("two humps, a 3 m/s hoist".to_string(), slower));
    for (what, document) in cases {
        let run = run(&normalised(document), &|_| true).unwrap();
        assert!(run.contacts.len() > 10, "{what}");
        for (n, c) in run.contacts.iter().enumerate() {
            let j = c.face.plate.index();
            // Sampled maxima: the whole contact's force and penetration, per span the rest.
            let (mut force, mut penetration) = (0.0f64, f64::NEG_INFINITY);
            let mut per_span: Vec<(i64, [f64; 3])> = Vec::new();
            for s in c.segments.clone() {
                let segment = &run.segments[s];
                let span = segment.span[j];
                if per_span.last().is_none_or(|p| p.0 != span) {
                    per_span.push((span, [0.0; 3]));
                }
                let values = &mut per_span.last_mut().unwrap().1;
                for i in 0..=32 {
                    let tau = segment.tau[0] + (segment.tau[1] - segment.tau[0]) * i as f64 / 32.0;
                    let load = run.load_at(s, c.face, tau);
                    force = force.max(load.force);
                    penetration = penetration.max(load.kinematics.penetration);
                    for (value, of) in
                        values.iter_mut().zip([load.bunton_below, load.bunton_above, load.bending_moment])
                    {
                        *value = value.max(of);
                    }
                }
            }
            let scale = c.max_skip_force.value.abs().max(1e-12);
            let not_exceeded = |reported: f64, sampled: f64, name: &str| {
                assert!(
                    sampled <= reported + 1e-9 * scale,
                    "{what}: contact {n} {name}: sampled {sampled} above the reported maximum {reported}"
                );
                // Attained: 33 samples a step come within ~1e-5 of a smooth maximum.
                assert!(
                    reported <= sampled + 1e-3 * scale,
                    "{what}: contact {n} {name}: reported {reported} far above every sample {sampled}"
                );
            };
            not_exceeded(c.max_skip_force.value, force, "force");
            not_exceeded(c.max_penetration.value, penetration, "penetration");
            assert_eq!(c.pieces.len(), per_span.len(), "{what}: contact {n} one piece per span");
            for (piece, (span, sampled)) in c.pieces.iter().zip(&per_span) {
                assert_eq!(piece.span, *span);
                not_exceeded(piece.bunton_below.value, sampled[0], "bunton below");
                not_exceeded(piece.bunton_above.value, sampled[1], "bunton above");
                not_exceeded(piece.bending_moment.value, sampled[2], "bending moment");
            }
            // The force maximum read back where it is reported.
            let s = c.segments.clone().find(|&s| run.segments[s].tau[1] >= c.max_skip_force.tau).unwrap();
            let read = run.load_at(s, c.face, c.max_skip_force.tau).force;
            close(
                &format!("{what}: contact {n} force at its maximum"),
                read,
                c.max_skip_force.value,
                1e-8,
                1e-12,
            );
        }
    }
}

/// A contact that begins and ends between the points a step checks is found, not stepped
/// over (issue: "every contact start and end located"): the bottom plate, pushed off by the
/// top plate's first contact while moving towards guide B, turns back just inside B's face.
/// Its free path is computed first (a tight run, 10 000 history points, the apex of its
/// approach to B); shifting its start by the apex gap plus ε makes the apex penetrate B by ε.
/// At ε = 1e-7 and 1e-8 m such a touch lasts ~0.007 and ~0.002 of the contact's time scale,
/// shorter than a quarter of the steps taken there: the quarter-point checks alone miss it
/// (measured when this test was written), the Bernstein search of the step's quintic finds it.
#[test]
fn a_grazing_contact_between_the_checked_points_is_found() {
    let start = |offset: f64, tolerance: f64, points: usize| {
        let mut document = datum_json("rigid_skip", 0.0, 0.01, 0.6);
        document["initial"] = json!({ "bottom_plate_offset_m": offset, "bottom_plate_velocity_m_s": -0.1 });
        document["solver"] = json!({ "tolerance": tolerance });
        document["history"] = json!({ "points": points });
        simulate(&normalised(document), &|_| true).expect("the run")
    };
    let free = start(0.0, 1e-12, 10_000);
    let history = free.history.as_ref().expect("a history");
    let gaps = history.bottom_gap_b_m.as_ref().expect("the bottom plate's gap to B");
    let apex = (1..gaps.len()).find(|&i| gaps[i] > gaps[i - 1]).expect("the plate turns back") - 1;
    let (apex_gap, apex_height) = (gaps[apex], history.height_m[apex]);
    assert!(apex_gap > 0.004 && apex_gap < 0.007, "the free approach to B: {apex_gap} m");
    // The contacts before the bottom plate's first contact with A, as (plate, guide, row).
    let early = |result: &shaftslam::sustained::SustainedResult| -> Vec<usize> {
        let c = &result.contacts;
        let first_bottom_a =
            (0..c.plate.len()).find(|&k| c.plate[k] == "bottom" && c.guide[k] == "A").unwrap();
        (0..first_bottom_a).filter(|&k| c.plate[k] == "bottom" && c.guide[k] == "B").collect()
    };
    for epsilon in [1e-7, 1e-8] {
        let touched = start(-(apex_gap + epsilon), 1e-8, 0);
        let rows = early(&touched);
        assert_eq!(rows.len(), 1, "ε = {epsilon}: one touch of B, {:?}", touched.contacts.start_height_m);
        let k = rows[0];
        let c = &touched.contacts;
        assert!(
            (c.start_height_m[k] - apex_height).abs() < 0.02,
            "ε = {epsilon}: at {} m",
            c.start_height_m[k]
        );
        assert!(c.end_height_m[k] > c.start_height_m[k]);
        // The guide barely pushes back on so small a penetration: the apex's own ε.
        close(&format!("ε = {epsilon}: penetration"), c.max_penetration_m[k], epsilon, 0.2, 0.0);
        // Clear of B by ε: no touch.
        let missed = start(-(apex_gap - epsilon), 1e-8, 0);
        assert!(early(&missed).is_empty(), "ε = {epsilon}: clear of B, yet a contact");
    }
}
