//! Reports of sustained-slamming runs and of their Monte Carlo studies (sustained.md §4): the
//! plates' paths across the free play against height with the contacts marked, the envelope
//! per bunton level, the bending moment per span, the return map and the energy after each
//! contact, the contact table, the regime with its criterion.

use super::plot::{Plot, Series};
use super::{escape, num, Page};
use crate::sustained::result::{SustainedHistory, SustainedInputs};
use crate::sustained::{request::Misalignment, MonteCarloResult, SustainedModel, SustainedResult};

/// Contact rows printed (the CSV has them all).
const MAX_CONTACT_ROWS: usize = 60;

/// The sustained model in a few lines.
fn model_lines(model: SustainedModel) -> Vec<String> {
    let skip = match model {
        SustainedModel::Corner => {
            "Model `corner`: one degree of freedom, the top slipper plate with the effective mass \
             m_e = m·I_G/(I_G + m·l₁²) (thesis eq. 2.7) — the thesis' event carried across contacts."
        }
        SustainedModel::RigidSkip => {
            "Model `rigid_skip`: the skip as a rigid body (lateral translation of its centre of gravity \
             and a small rotation), its top and bottom slipper plates each facing guide A and guide B."
        }
    };
    vec![
        "Sustained slamming (sustained.md): after one slam the skip crosses its free play, strikes the \
         opposite guide and slams again, contact after contact up the shaft."
            .into(),
        skip.into(),
        "Every span of both guide strings behaves as the single event's span (model.md: a continuous \
         beam on elastic buntons, axial compression p·P_cr, secondary stiffening); the guide is massless, \
         so the contact force is the single-event force law at the plate's penetration and position."
            .into(),
        "Free flight between contacts; every contact start and end located. Two plates on adjacent spans \
         of one guide are not coupled through their shared bunton (counted below). No friction; damping \
         only through the optional contact dashpot (ζ = 0: the thesis' undamped model)."
            .into(),
    ]
}

/// Values of `ys` at heights `at`, linear between the samples `(xs, ys)` (xs increasing).
fn interpolate(xs: &[f64], ys: &[f64], at: f64) -> f64 {
    match xs.partition_point(|&x| x < at) {
        0 => ys.first().copied().unwrap_or(f64::NAN),
        i if i >= xs.len() => ys.last().copied().unwrap_or(f64::NAN),
        i => {
            let (x0, x1, y0, y1) = (xs[i - 1], xs[i], ys[i - 1], ys[i]);
            if x1 > x0 {
                y0 + (y1 - y0) * (at - x0) / (x1 - x0)
            } else {
                y1
            }
        }
    }
}

fn inputs_rows(i: &SustainedInputs, r: &SustainedResult) -> Vec<(&'static str, String)> {
    let misalignment = match &i.misalignment {
        Misalignment::None => "none (straight guides)".to_string(),
        Misalignment::Generated { rms_m, seed } => {
            format!("generated, RMS {} mm, seed {seed}", num(rms_m * 1e3))
        }
        Misalignment::Table { first_level, a_m, b_m } => format!(
            "table: {} offsets of guide A and {} of guide B from bunton level {first_level}",
            a_m.len(),
            b_m.len()
        ),
    };
    let mut rows = vec![
        (
            "Model",
            escape(match r.model {
                SustainedModel::Corner => "corner (effective mass, 1 degree of freedom)",
                SustainedModel::RigidSkip => "rigid skip (translation and rotation, 4 plate faces)",
            }),
        ),
        ("Skip mass m", format!("{} kg", num(i.mass_kg))),
        ("Moment of inertia I_G", format!("{} kg·m²", num(i.inertia_kg_m2))),
        (
            "Plates above / below the centre of gravity l₁, l₂",
            format!("{} m, {} m", num(i.top_plate_above_cg_m), num(i.bottom_plate_below_cg_m)),
        ),
        ("Effective mass m_e", format!("{} kg", num(i.effective_mass_kg))),
        (
            "Free play to guides A, B",
            format!("{} mm, {} mm", num(i.clearance_a_m * 1e3), num(i.clearance_b_m * 1e3)),
        ),
        ("Hoisting speed v_s", format!("{} m/s", num(i.hoisting_speed_m_s))),
        ("Impact velocity u₀", format!("{} m/s", num(i.impact_velocity_m_s))),
        ("Hoisting distance", format!("{} spans of {} m", num(i.spans), num(r.scales.span_m))),
        ("Contact damping ratio ζ", num(i.contact_damping_ratio)),
        ("Misalignment", escape(&misalignment)),
    ];
    if r.model == SustainedModel::RigidSkip {
        rows.push((
            "Bottom plate at the start",
            format!(
                "{} mm from the middle of its free play, {} m/s",
                num(i.bottom_plate_offset_m * 1e3),
                num(i.bottom_plate_velocity_m_s)
            ),
        ));
    }
    let d = &r.parameters;
    rows.push((
        "Single-event parameters of the first impact",
        escape(&format!(
            "r = {}, k̄ = {}, p = {}, V̄s = {}, ξ₀ = {}, Ẏ₀ = {}",
            num(d.r),
            d.k_bar.map(num).unwrap_or_else(|| "none".into()),
            num(d.p),
            num(d.v_bar),
            num(d.xi0),
            num(d.y_dot0)
        )),
    ));
    rows.push((
        "Guide",
        escape(&format!(
            "k_g = {} N/m, Euler load {} N, force scale {} N",
            num(r.scales.midspan_stiffness_n_per_m),
            num(r.scales.euler_load_n),
            num(r.scales.force_n)
        )),
    ));
    rows
}

/// The report of a sustained-slamming run.
pub fn sustained(r: &SustainedResult, generated: &str) -> String {
    let mut page = Page::new(
        "Sustained slamming report",
        "The skip slamming from guide to guide up the shaft: contacts, envelopes and regime",
        &r.id,
        &r.engine_version,
        generated,
    );
    page.h2("Inputs");
    page.meta_table(&inputs_rows(&r.inputs, r));

    let s = &r.summary;
    page.h2("Results");
    page.meta_table(&[
        ("Contacts", s.contacts.to_string()),
        (
            "Largest bunton force",
            format!(
                "{} kN ({} × the skip's weight)",
                num(s.max_bunton_force_n * 1e-3),
                num(s.max_bunton_force_over_weight)
            ),
        ),
        ("Largest skip force", format!("{} kN", num(s.max_skip_force_n * 1e-3))),
        ("Largest bending moment", format!("{} kN·m", num(s.max_bending_moment_n_m * 1e-3))),
        ("Largest impact velocity", format!("{} m/s", num(s.max_impact_velocity_m_s))),
        ("Hoisted distance", format!("{} m", num(s.hoisted_distance_m))),
        ("Regime", format!("<strong>{}</strong>", escape(&r.regime.classification))),
        ("Criterion", escape(&r.regime.criterion)),
        (
            "Lateral kinetic energy, last half",
            format!(
                "mean {} kJ, largest {} kJ (largest of the run {} kJ); trend {} % per span",
                num(r.regime.last_half_mean_j * 1e-3),
                num(r.regime.last_half_max_j * 1e-3),
                num(r.regime.max_j * 1e-3),
                num(r.regime.last_half_growth_per_span * 100.0)
            ),
        ),
        (
            "Plates on adjacent spans of one guide",
            format!(
                "{} times, {} % of the run (their shared bunton is not coupled: an approximation)",
                r.adjacent_span_overlaps.count,
                num(r.adjacent_span_overlaps.fraction_of_run * 100.0)
            ),
        ),
    ]);

    page.raw("<section class=\"plots\">\n");
    page.h2("Plots");
    let (a_x, a_y, b_x, b_y);
    let mut plots: Vec<(Plot<'_>, String)> = Vec::new();
    let c = &r.contacts;
    // Contacts marked where they start: on the face of the guide struck, at the plate that
    // struck it (a plate meets a face at penetration 0). The faces are straight between bunton
    // levels, so reading them off the samples is exact but at a level between two samples,
    // where reading the plate's own coarse path was not (a dot up to 0.5 m off the face).
    let marks = |guide: &str, h: &SustainedHistory| -> (Vec<f64>, Vec<f64>) {
        (0..c.len())
            .filter(|&k| c.guide[k] == guide)
            .filter_map(|k| {
                let (y, gap) = match (c.plate[k].as_str(), guide) {
                    ("top", "A") => (&h.top_plate_y_m, &h.top_gap_a_m),
                    ("top", _) => (&h.top_plate_y_m, &h.top_gap_b_m),
                    (_, "A") => (h.bottom_plate_y_m.as_ref()?, h.bottom_gap_a_m.as_ref()?),
                    _ => (h.bottom_plate_y_m.as_ref()?, h.bottom_gap_b_m.as_ref()?),
                };
                let sign = if guide == "A" { 1.0 } else { -1.0 };
                let face: Vec<f64> = y.iter().zip(gap).map(|(y, g)| y + sign * g).collect();
                Some((c.start_height_m[k], interpolate(&h.height_m, &face, c.start_height_m[k]) * 1e3))
            })
            .unzip()
    };
    if let Some(h) = &r.history {
        let top: Vec<f64> = h.top_plate_y_m.iter().map(|y| y * 1e3).collect();
        let face_a: Vec<f64> =
            h.top_plate_y_m.iter().zip(&h.top_gap_a_m).map(|(y, g)| (y + g) * 1e3).collect();
        let face_b: Vec<f64> =
            h.top_plate_y_m.iter().zip(&h.top_gap_b_m).map(|(y, g)| (y - g) * 1e3).collect();
        let mut series = vec![
            Series { label: "top plate".into(), x: &h.height_m, y: top },
            Series { label: "guide A face at the top plate".into(), x: &h.height_m, y: face_a },
            Series { label: "guide B face at the top plate".into(), x: &h.height_m, y: face_b },
        ];
        (a_x, a_y) = marks("A", h);
        (b_x, b_y) = marks("B", h);
        if let Some(bottom) = &h.bottom_plate_y_m {
            series.push(Series {
                label: "bottom plate".into(),
                x: &h.height_m,
                y: bottom.iter().map(|y| y * 1e3).collect(),
            });
        }
        let mut points = Vec::new();
        for (label, x, y) in [("contacts on A", &a_x, &a_y), ("contacts on B", &b_x, &b_y)] {
            if !x.is_empty() {
                points.push(Series { label: label.into(), x, y: y.clone() });
            }
        }
        plots.push((
            Plot {
                title: "Plates across the free play".into(),
                x_label: "height hoisted since the first impact, m".into(),
                y_label: "lateral position, mm (towards A +)".into(),
                series,
                markers: Vec::new(),
                points,
                ..Default::default()
            },
            "Both plates' lateral positions against height, between the faces of guides A and B (shown at \
             the top plate; they move with misalignment); dots: contact starts, on the face struck."
                .into(),
        ));
    } else {
        page.note("The run was computed without histories (history.points 0): no path plots.");
    }
    let e = &r.envelopes;
    plots.push((
        Plot {
            title: "Envelope per bunton level".into(),
            x_label: "bunton level height, m".into(),
            y_label: "largest bunton force, kN".into(),
            series: Vec::new(),
            markers: Vec::new(),
            points: vec![
                Series {
                    label: "guide A".into(),
                    x: &e.buntons.height_m,
                    y: e.buntons.guide_a_max_bunton_force_n.iter().map(|f| f * 1e-3).collect(),
                },
                Series {
                    label: "guide B".into(),
                    x: &e.buntons.height_m,
                    y: e.buntons.guide_b_max_bunton_force_n.iter().map(|f| f * 1e-3).collect(),
                },
            ],
            ..Default::default()
        },
        "The largest force on each bunton level of each guide over the run (0 where never loaded).".into(),
    ));
    let span_index: Vec<f64> = e.spans.span.iter().map(|&s| s as f64).collect();
    plots.push((
        Plot {
            title: "Largest bending moment per span".into(),
            x_label: "span".into(),
            y_label: "bending moment, kN·m".into(),
            series: Vec::new(),
            markers: Vec::new(),
            points: vec![
                Series {
                    label: "guide A".into(),
                    x: &span_index,
                    y: e.spans.guide_a_max_bending_moment_n_m.iter().map(|m| m * 1e-3).collect(),
                },
                Series {
                    label: "guide B".into(),
                    x: &span_index,
                    y: e.spans.guide_b_max_bending_moment_n_m.iter().map(|m| m * 1e-3).collect(),
                },
            ],
            ..Default::default()
        },
        "The largest bending moment in each span of each guide over the run.".into(),
    ));
    let map = &r.regime.return_map;
    let diagonal_extent = map
        .impact_velocity_m_s
        .iter()
        .chain(&map.next_impact_velocity_m_s)
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0_f64, f64::max);
    let diagonal = [0.0, diagonal_extent];
    plots.push((
        Plot {
            title: "Return map".into(),
            x_label: "impact velocity of contact n, m/s".into(),
            y_label: "of contact n + 1, m/s".into(),
            series: vec![Series { label: "equal".into(), x: &diagonal, y: diagonal.to_vec() }],
            markers: Vec::new(),
            points: vec![Series {
                label: String::new(),
                x: &map.impact_velocity_m_s,
                y: map.next_impact_velocity_m_s.clone(),
            }],
            ..Default::default()
        },
        "Impact velocity of each contact against the previous one: a bounded regime gathers, a growing \
         one climbs away from the origin."
            .into(),
    ));
    plots.push((
        Plot {
            title: "Lateral kinetic energy after each contact".into(),
            x_label: "height at the contact's end, m".into(),
            y_label: "kinetic energy, kJ".into(),
            series: vec![Series {
                label: String::new(),
                x: &r.regime.end_height_m,
                y: r.regime.kinetic_energy_j.iter().map(|j| j * 1e-3).collect(),
            }],
            markers: Vec::new(),
            points: Vec::new(),
            ..Default::default()
        },
        "The skip's lateral kinetic energy as each contact ends: its trend decides the regime.".into(),
    ));
    page.figures(&plots);
    page.raw("</section>\n");

    page.h2("Contacts");
    let rows: Vec<Vec<String>> = (0..c.len().min(MAX_CONTACT_ROWS))
        .map(|k| {
            vec![
                (k + 1).to_string(),
                c.guide[k].clone(),
                c.plate[k].clone(),
                num(c.start_height_m[k]),
                num(c.impact_velocity_m_s[k]),
                if c.ended[k] {
                    num(c.rebound_velocity_m_s[k])
                } else {
                    "in contact at the run's end".into()
                },
                num(c.max_skip_force_n[k] * 1e-3),
                format!("{} (level {})", num(c.max_bunton_force_n[k] * 1e-3), c.bunton_level[k]),
                num(c.max_bending_moment_n_m[k] * 1e-3),
                num(c.max_penetration_m[k] * 1e3),
                num(c.contact_time_s[k] * 1e3),
            ]
        })
        .collect();
    page.table(
        &[
            "#",
            "guide",
            "plate",
            "start, m",
            "impact, m/s",
            "rebound, m/s",
            "skip force, kN",
            "bunton force, kN",
            "moment, kN·m",
            "penetration, mm",
            "time, ms",
        ],
        &[true, false, false, true, true, true, true, true, true, true, true],
        &rows,
    );
    if c.len() > MAX_CONTACT_ROWS {
        page.note(&format!(
            "The first {MAX_CONTACT_ROWS} of {} contacts; the CSV of the result has them all.",
            c.len()
        ));
    }
    let cut = c.ended.iter().filter(|e| !**e).count();
    if cut > 0 {
        page.note(&format!(
            "{cut} contact{} still in progress when the run reached its hoisting distance: cut there              (`ended` false in the downloads), with the maxima reached until then.",
            if cut == 1 { " was" } else { "s were" }
        ));
    }
    if !r.warnings.is_empty() {
        page.h3("Warnings");
        page.list(&r.warnings);
    }
    page.h2("Model, assumptions and accuracy");
    page.list(&model_lines(r.model));
    let a = &r.accuracy;
    page.note(&format!(
        "Accuracy: {} at local tolerance {}, {} steps ({} rejected), {} force-law solves; estimated \
         relative error {}; contact starts, ends and maxima {}.",
        a.method,
        num(a.tolerance),
        a.steps,
        a.rejected_steps,
        a.force_solves,
        num(a.estimated_relative_error),
        if a.located_between_steps { "located between steps" } else { "at steps" }
    ));
    page.finish(&r.id, &r.engine_version, generated)
}

/// The report of a Monte Carlo study over misalignment seeds.
pub fn monte_carlo(r: &MonteCarloResult, generated: &str) -> String {
    let mut page = Page::new(
        "Sustained slamming: Monte Carlo report",
        "The same shaft over many generated misalignments: the distribution of the largest bunton force",
        &r.id,
        &r.engine_version,
        generated,
    );
    let growing = r.classification.iter().filter(|c| *c == "growing").count();
    let bounded = r.classification.iter().filter(|c| *c == "bounded").count();
    page.h2("Results");
    page.meta_table(&[
        ("Seeds run", r.seeds.len().to_string()),
        ("Mean of the largest bunton force", format!("{} kN", num(r.mean_max_bunton_force_n * 1e-3))),
        (
            "Runs growing / bounded / decaying",
            format!("{growing} / {bounded} / {}", r.seeds.len() - growing - bounded),
        ),
        ("Fraction growing", num(r.fraction_growing)),
    ]);
    let rows: Vec<Vec<String>> = r
        .quantiles
        .probability
        .iter()
        .zip(&r.quantiles.value_n)
        .map(|(p, v)| vec![num(*p), num(v * 1e-3)])
        .collect();
    page.h3("Quantiles of the largest bunton force");
    page.table(&["probability", "largest bunton force, kN"], &[true, true], &rows);
    let h = &r.histogram;
    // The histogram as a step curve: each bin's count held across it.
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for (i, &count) in h.counts.iter().enumerate() {
        x.extend([h.edges_n[i] * 1e-3, h.edges_n[i + 1] * 1e-3]);
        y.extend([count as f64, count as f64]);
    }
    let seeds: Vec<f64> = r.seeds.iter().map(|&s| s as f64).collect();
    page.figures(&[
        (
            Plot {
                title: "Histogram of the largest bunton force".into(),
                x_label: "largest bunton force of a run, kN".into(),
                y_label: "runs".into(),
                series: vec![Series { label: String::new(), x: &x, y }],
                markers: Vec::new(),
                points: Vec::new(),
                ..Default::default()
            },
            "How many runs reached each largest bunton force.".into(),
        ),
        (
            Plot {
                title: "Largest bunton force per seed".into(),
                x_label: "misalignment seed".into(),
                y_label: "largest bunton force, kN".into(),
                series: Vec::new(),
                markers: Vec::new(),
                points: vec![Series {
                    label: String::new(),
                    x: &seeds,
                    y: r.max_bunton_force_n.iter().map(|f| f * 1e-3).collect(),
                }],
                ..Default::default()
            },
            "Each run's largest bunton force.".into(),
        ),
    ]);
    page.h2("Model and assumptions");
    page.list(&model_lines(SustainedModel::RigidSkip)[..1]);
    page.note(
        "Each seed is one sustained-slamming run of the same shaft with its own generated misalignment \
         (independent Gaussian offsets per bunton level of the given RMS); a run is classified by the \
         trend of its lateral kinetic energy over its last half (each run's result states the criterion).",
    );
    page.finish(&r.id, &r.engine_version, generated)
}
