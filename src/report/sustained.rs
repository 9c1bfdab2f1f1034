//! Reports of sustained-slamming runs and of their Monte Carlo studies (sustained.md §4): the
//! plates' paths across the free play against height with the contacts marked, the envelope
//! per bunton level, the bending moment per span, the return map and the energy after each
//! contact, the contact table, the regime with its criterion.

use super::plot::{Plot, Reference, Series};
use super::{escape, num, Page};
use crate::case::{DimensionlessParameters, GuideModelInput, GuideShape, Scales};
use crate::sustained::result::{ContactTable, SustainedHistory, SustainedInputs};
use crate::sustained::{request::Misalignment, MonteCarloResult, SustainedModel, SustainedResult};

/// The palette colours of guides A and B (green and gold), wherever a plot marks something of
/// one guide (its contacts, its envelopes): the page's colours for them (`GUIDE_A`, `GUIDE_B`
/// of frontend/src/sustained.ts), and apart from the plates' (blue and red).
const GUIDE_COLOURS: [usize; 2] = [2, 4];

/// Contact rows printed (the CSV has them all).
const MAX_CONTACT_ROWS: usize = 60;

/// Spans of the run the free-play figure shows: a few crossings of the free play, each a
/// small fraction of a span, stay apart at the figure's width (over a run of 100 spans they
/// merge into a band). The page's free-play view opens on the same spans.
const FREE_PLAY_SPANS: f64 = 5.0;

/// The sustained model in a few lines. `overlaps_counted`: the report counts the times two
/// plates shared a bunton (a run's does, in its results above; a Monte Carlo study's has no
/// such count, so it does not point to one).
fn model_lines(model: SustainedModel, guide_model: GuideModelInput, overlaps_counted: bool) -> Vec<String> {
    let skip = match model {
        SustainedModel::Corner => {
            "Model corner: one degree of freedom, the top slipper plate with the effective mass \
             m_e = m·I_G/(I_G + m·l₁²) (thesis eq. 2.7) — the thesis' event carried across contacts."
        }
        SustainedModel::RigidSkip => {
            "Model rigid skip: the skip as a rigid body (lateral translation of its centre of gravity \
             and a small rotation), its top and bottom slipper plates each facing guide A and guide B."
        }
    };
    let axial = match guide_model {
        GuideModelInput::SecondaryStiffening => "secondary stiffening",
        GuideModelInput::Linear => "no secondary stiffening (the linear guide: axial springs ignored)",
    };
    vec![
        "Sustained slamming (sustained.md): after one slam the skip crosses its free play, strikes the \
         opposite guide and slams again, contact after contact up the shaft."
            .into(),
        skip.into(),
        format!(
            "Every span of both guide strings behaves as the single event's span (model.md: a continuous \
             beam on elastic buntons, axial compression p·P_cr, {axial}); the guide is massless, so the \
             contact force is the single-event force law at the plate's penetration and position."
        ),
        format!(
            "Free flight between contacts; every contact start and end located. Two plates on adjacent \
             spans of one guide are not coupled through their shared bunton{}. No friction; damping only \
             through the optional contact dashpot (ζ = 0: the thesis' undamped model).",
            if overlaps_counted { " (counted under Results)" } else { "" }
        ),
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

/// The plates' paths, the guide faces they meet and the contact starts, in mm against height:
/// the data of the two path figures (the whole paths, and the free play between the faces).
struct Paths<'a> {
    height: &'a [f64],
    /// (label, positions); the top plate first.
    plates: Vec<(&'static str, Vec<f64>)>,
    /// The guide faces: two when both plates meet the same faces, else two per plate.
    faces: Vec<Face>,
    /// (label, heights, positions) of the contact starts on each guide.
    contacts: Vec<(&'static str, usize, Vec<f64>, Vec<f64>)>,
}

/// A guide face where a plate meets it, in mm against height.
struct Face {
    label: &'static str,
    mm: Vec<f64>,
    /// Guide A's face (B's: false).
    of_a: bool,
    /// The plate (by index into `Paths::plates`) whose face it is; `None`: both plates'.
    plate: Option<usize>,
}

impl<'a> Paths<'a> {
    fn of(h: &'a SustainedHistory, c: &ContactTable) -> Self {
        let mm = |v: &[f64]| v.iter().map(|y| y * 1e3).collect::<Vec<f64>>();
        // A face where a plate meets it: the plate's position plus its gap (towards A positive).
        let face = |y: &[f64], gap: &[f64], sign: f64| -> Vec<f64> {
            y.iter().zip(gap).map(|(y, g)| (y + sign * g) * 1e3).collect()
        };
        let top = [face(&h.top_plate_y_m, &h.top_gap_a_m, 1.0), face(&h.top_plate_y_m, &h.top_gap_b_m, -1.0)];
        let bottom = match (&h.bottom_plate_y_m, &h.bottom_gap_a_m, &h.bottom_gap_b_m) {
            (Some(y), Some(a), Some(b)) => Some([face(y, a, 1.0), face(y, b, -1.0)]),
            _ => None,
        };
        let mut plates = vec![("top plate", mm(&h.top_plate_y_m))];
        if let Some(y) = &h.bottom_plate_y_m {
            plates.push(("bottom plate", mm(y)));
        }
        // The plates meet the same faces unless the guides are misaligned (the plates are at
        // different heights, so at different bunton levels); a micrometre is far below a
        // misalignment anyone asks for and far above the rounding of y + gap.
        let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(a, b)| (a - b).abs() <= 1e-3);
        let faces = match &bottom {
            Some(b) if !(same(&top[0], &b[0]) && same(&top[1], &b[1])) => {
                let [top_a, top_b] = top.clone();
                let [bottom_a, bottom_b] = b.clone();
                vec![
                    Face { label: "guide A face at the top plate", mm: top_a, of_a: true, plate: Some(0) },
                    Face { label: "guide B face at the top plate", mm: top_b, of_a: false, plate: Some(0) },
                    Face {
                        label: "guide A face at the bottom plate",
                        mm: bottom_a,
                        of_a: true,
                        plate: Some(1),
                    },
                    Face {
                        label: "guide B face at the bottom plate",
                        mm: bottom_b,
                        of_a: false,
                        plate: Some(1),
                    },
                ]
            }
            _ => {
                let [a, b] = top.clone();
                vec![
                    Face { label: "guide A face", mm: a, of_a: true, plate: None },
                    Face { label: "guide B face", mm: b, of_a: false, plate: None },
                ]
            }
        };
        // Contacts marked where they start: on the face of the guide struck, at the plate that
        // struck it (a plate meets a face at penetration 0). The faces are straight between bunton
        // levels, so reading them off the samples is exact but at a level between two samples,
        // where reading the plate's own coarse path was not (a dot up to 0.5 m off the face).
        let contacts = [("contacts on A", "A", 0), ("contacts on B", "B", 1)]
            .into_iter()
            .map(|(label, guide, side)| {
                let (x, y) = (0..c.len())
                    .filter(|&k| c.guide[k] == guide)
                    .filter_map(|k| {
                        let faces = if c.plate[k] == "top" { &top } else { bottom.as_ref()? };
                        Some((
                            c.start_height_m[k],
                            interpolate(&h.height_m, &faces[side], c.start_height_m[k]),
                        ))
                    })
                    .unzip();
                (label, side, x, y)
            })
            .filter(|(_, _, x, _): &(_, _, Vec<f64>, _)| !x.is_empty())
            .collect();
        Paths { height: &h.height_m, plates, faces, contacts }
    }

    /// The samples up to `height_m`: the whole run when it is shorter.
    fn samples_to(&self, height_m: f64) -> usize {
        self.height.partition_point(|&z| z <= height_m).max(1)
    }

    /// The free play in mm over the first `n` samples: from the lowest face of B to the
    /// highest of A, with a quarter of that again on either side to show where the plates go
    /// beyond the faces.
    fn free_play(&self, n: usize) -> (f64, f64) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for f in &self.faces {
            let face = &f.mm[..n];
            if f.of_a {
                hi = face.iter().copied().fold(hi, f64::max);
            } else {
                lo = face.iter().copied().fold(lo, f64::min);
            }
        }
        let pad = ((hi - lo) / 4.0).max(0.5);
        (lo - pad, hi + pad)
    }

    /// The first `n` samples' plot, its ordinates `y_range` when given.
    fn plot(&'a self, title: &str, n: usize, y_range: Option<(f64, f64)>) -> Plot<'a> {
        let height = &self.height[..n];
        let end = height[n - 1];
        let curve = |label: &str, y: &[f64]| Series { label: label.into(), x: height, y: y[..n].to_vec() };
        Plot {
            title: title.into(),
            x_label: "height hoisted since the first impact, m".into(),
            y_label: "lateral position, mm (towards A +)".into(),
            series: self.plates.iter().map(|(label, y)| curve(label, y)).collect(),
            references: self
                .faces
                .iter()
                .map(|f| Reference { curve: curve(f.label, &f.mm), colour_of: f.plate })
                .collect(),
            points: self
                .contacts
                .iter()
                .map(|(label, _, x, y)| {
                    let k = x.partition_point(|&z| z <= end);
                    Series { label: (*label).into(), x: &x[..k], y: y[..k].to_vec() }
                })
                .collect(),
            point_colours: self.contacts.iter().map(|&(_, side, _, _)| GUIDE_COLOURS[side]).collect(),
            y_range,
            markers: Vec::new(),
        }
    }
}

/// The seeds of a Monte Carlo study in a few words: a range when they follow one another.
fn seeds_text(seeds: &[u64]) -> String {
    let consecutive = seeds.windows(2).all(|w| w[0].checked_add(1) == Some(w[1]));
    match (seeds.first(), seeds.last()) {
        (Some(first), Some(last)) if consecutive && seeds.len() > 1 => {
            format!("{first} to {last} ({} seeds)", seeds.len())
        }
        _ if seeds.len() <= 10 => seeds.iter().map(u64::to_string).collect::<Vec<_>>().join(", "),
        _ => format!("{} seeds (listed in the CSV)", seeds.len()),
    }
}

/// The inputs of a run (or of every run of a study) as report rows.
fn inputs_rows(
    i: &SustainedInputs,
    model: SustainedModel,
    d: &DimensionlessParameters,
    scales: &Scales,
) -> Vec<(&'static str, String)> {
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
            escape(match model {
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
        ("Hoisting distance", format!("{} spans of {} m", num(i.spans), num(scales.span_m))),
        ("Contact damping ratio ζ", num(i.contact_damping_ratio)),
        ("Misalignment", escape(&misalignment)),
        ("First impact", format!("top plate into guide {}", i.first_impact_guide.name())),
        (
            "Guide model",
            escape(match i.guide_model {
                GuideModelInput::SecondaryStiffening => "secondary stiffening (axial end springs)",
                GuideModelInput::Linear => "linear (no axial restraint; axial springs ignored)",
            }),
        ),
        (
            "Guide shape",
            match i.guide_shape {
                GuideShape::Fourier { terms } => format!("Fourier series, {terms} terms"),
                GuideShape::Exact => "exact closed form".into(),
            },
        ),
    ];
    if model == SustainedModel::RigidSkip {
        rows.push((
            "Bottom plate at the start",
            format!(
                "{} mm from the middle of its free play, {} m/s",
                num(i.bottom_plate_offset_m * 1e3),
                num(i.bottom_plate_velocity_m_s)
            ),
        ));
    }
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
            "k_g = {} N/m, k_b = r·k_g = {} N/m, Euler load {} N, force scale {} N",
            num(scales.midspan_stiffness_n_per_m),
            num(d.r * scales.midspan_stiffness_n_per_m),
            num(scales.euler_load_n),
            num(scales.force_n)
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
    page.meta_table(&inputs_rows(&r.inputs, r.model, &r.parameters, &r.scales));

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
            "Convergence check",
            r.convergence_check.as_ref().map_or_else(
                || {
                    "not asked for (convergence_check: the same run at a tenth of the tolerance, compared)"
                        .to_string()
                },
                |c| escape(&c.verdict),
            ),
        ),
        (
            "Lateral kinetic energy, last half",
            format!(
                "mean {} kJ, largest {} kJ (largest of the run {} kJ); trend {} % per span (over the whole \
                 run: {} % per span)",
                num(r.regime.last_half_mean_j * 1e-3),
                num(r.regime.last_half_max_j * 1e-3),
                num(r.regime.max_j * 1e-3),
                num(r.regime.last_half_growth_per_span * 100.0),
                num(r.regime.growth_per_span * 100.0)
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
    let paths = r.history.as_ref().map(|h| Paths::of(h, &r.contacts));
    let mut plots: Vec<(Plot<'_>, String)> = Vec::new();
    if let Some(paths) = &paths {
        let all = paths.height.len();
        let first = paths.samples_to(FREE_PLAY_SPANS * r.scales.span_m);
        let free_play = paths.free_play(first);
        let faces = if paths.faces.len() > 2 {
            "dashed: the faces of guides A and B each plate meets (they move with the misalignment, \
             level by level)"
        } else {
            "dashed: the faces of guides A and B"
        };
        plots.push((
            paths.plot("Plates' paths against height", all, None),
            format!(
                "Both plates' lateral positions against height; {faces}; dots: contact starts, on the face \
                 struck. Beyond a face a plate is in contact, pushing the guide aside; Fig. {} zooms to the \
                 free play.",
                page.figure_count() + 2
            ),
        ));
        plots.push((
            paths.plot("Plates across the free play", first, Some(free_play)),
            // The range to a tenth of a millimetre: it is a view, not a result.
            format!(
                "Fig. {} {}across the free play between the guide faces (dashed), drawn from {:.1} mm to \
                 {:.1} mm: the plates crossing from face to face; where a path leaves the plot the plate is \
                 in contact, beyond the face.",
                page.figure_count() + 1,
                if first < all {
                    format!("over the first {} spans, ", num(FREE_PLAY_SPANS))
                } else {
                    String::new()
                },
                free_play.0,
                free_play.1
            ),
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
            point_colours: GUIDE_COLOURS.to_vec(),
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
            point_colours: GUIDE_COLOURS.to_vec(),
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
            x_label: "impact velocity n, m/s".into(),
            y_label: "impact velocity n + 1, m/s".into(),
            // The diagonal is what the map is read against, dashed as on the page.
            references: vec![Reference {
                curve: Series { label: "equal".into(), x: &diagonal, y: diagonal.to_vec() },
                colour_of: None,
            }],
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
            ..Default::default()
        },
        "The skip's lateral kinetic energy as each contact ends: its trend decides the regime.".into(),
    ));
    page.figures(&plots);
    page.raw("</section>\n");

    page.h2("Contacts");
    let c = &r.contacts;
    let rows: Vec<Vec<String>> = (0..c.len().min(MAX_CONTACT_ROWS))
        .map(|k| {
            vec![
                (k + 1).to_string(),
                c.guide[k].clone(),
                c.plate[k].clone(),
                num(c.start_height_m[k]),
                num(c.end_height_m[k]),
                c.span[k].to_string(),
                num(c.impact_velocity_m_s[k]),
                if c.ended[k] { num(c.rebound_velocity_m_s[k]) } else { "cut at the run's end".into() },
                num(c.max_skip_force_n[k] * 1e-3),
                num(c.max_bunton_force_n[k] * 1e-3),
                c.bunton_level[k].to_string(),
                num(c.max_bending_moment_n_m[k] * 1e-3),
                num(c.max_penetration_m[k] * 1e3),
                num(c.contact_time_s[k] * 1e3),
            ]
        })
        .collect();
    page.wide_table(
        &[
            "#",
            "guide",
            "plate",
            "start, m",
            "end, m",
            "span",
            "impact, m/s",
            "rebound, m/s",
            "skip force, kN",
            "bunton force, kN",
            "at level",
            "moment, kN·m",
            "penetration, mm",
            "time, ms",
        ],
        &[true, false, false, true, true, true, true, true, true, true, true, true, true, true],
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
            "{cut} contact{} still in progress when the run reached its hoisting distance: cut there \
             (\"ended\" false in the downloads), with the maxima reached until then.",
            if cut == 1 { " was" } else { "s were" }
        ));
    }
    if !r.warnings.is_empty() {
        page.h3("Warnings");
        page.list(&r.warnings);
    }
    page.h2("Model, assumptions and accuracy");
    page.list(&model_lines(r.model, r.inputs.guide_model, true));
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
    page.h2("Inputs");
    let mut inputs = vec![
        ("Seeds", seeds_text(&r.seeds)),
        ("Misalignment RMS", format!("{} mm, each seed its own generated offsets", num(r.rms_m * 1e3))),
    ];
    inputs.extend(
        inputs_rows(&r.inputs, r.model, &r.parameters, &r.scales)
            .into_iter()
            .filter(|(label, _)| *label != "Misalignment"),
    );
    page.meta_table(&inputs);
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
    page.list(&model_lines(r.model, r.inputs.guide_model, false));
    page.note(&format!(
        "Each seed is one sustained-slamming run of the same shaft with its own generated misalignment \
         (independent Gaussian offsets per bunton level and guide, RMS {} mm); a run is classified by the \
         trend of its lateral kinetic energy over its last half (each run's result states the criterion).",
        num(r.rms_m * 1e3)
    ));
    page.finish(&r.id, &r.engine_version, generated)
}
