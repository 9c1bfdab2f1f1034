//! The report of one slamming event (`GET /v1/simulations/{id}/report`).

use crate::case::{GuideModelInput, GuideShape, Integrator, PhysicalInput};
use crate::result::{History, HistorySi, Location, LocationSi, SimulationResult};

use super::plot::{Plot, Series};
use super::{escape, num, opt, Page};

/// The members of a physical description in document order: name, value, unit, meaning.
fn physical_rows(p: &PhysicalInput) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    let mut row = |name: &str, value: Option<f64>, unit: &str, meaning: &str| {
        if let Some(v) = value {
            rows.push(vec![meaning.to_string(), name.to_string(), num(v), unit.to_string()]);
        }
    };
    row("effective_mass_kg", p.effective_mass_kg, "kg", "Effective mass at the corner m_e");
    if let Some(skip) = &p.skip {
        row("skip.mass_kg", skip.mass_kg, "kg", "Skip mass m");
        row(
            "skip.inertia_kg_m2",
            skip.inertia_kg_m2,
            "kg·m²",
            "Skip inertia about its centre of gravity I_G",
        );
        row("skip.cg_to_corner_m", skip.cg_to_corner_m, "m", "Centre of gravity to impacting corner l₁");
    }
    row("span_m", p.span_m, "m", "Guide span = bunton spacing l");
    row("youngs_modulus_pa", p.youngs_modulus_pa, "Pa", "Young's modulus of the guide E");
    row("area_m2", p.area_m2, "m²", "Guide cross-section area A");
    row("second_moment_m4", p.second_moment_m4, "m⁴", "Guide second moment of area I");
    row("midspan_stiffness_n_per_m", p.midspan_stiffness_n_per_m, "N/m", "Guide midspan stiffness 48EI/l³");
    row("continuity_factor", p.continuity_factor, "–", "Continuity factor on the midspan stiffness");
    row("bunton_stiffness_n_per_m", p.bunton_stiffness_n_per_m, "N/m", "Bunton lateral stiffness k_b");
    row(
        "axial_spring_stiffness_n_per_m",
        p.axial_spring_stiffness_n_per_m,
        "N/m",
        "Axial end-spring stiffness k_a",
    );
    row("axial_load_ratio", p.axial_load_ratio, "–", "Axial compression P/P_cr");
    row("axial_force_n", p.axial_force_n, "N", "Axial compressive force P");
    row("hoisting_speed_m_s", p.hoisting_speed_m_s, "m/s", "Hoisting speed v_s");
    row("impact_velocity_m_s", p.impact_velocity_m_s, "m/s", "Lateral impact velocity u₀");
    row(
        "impact_position",
        p.impact_position,
        "–",
        "Impact position, fraction of the span above the bunton below",
    );
    row("impact_height_m", p.impact_height_m, "m", "Impact height above the bunton below");
    rows
}

fn guide_model(m: GuideModelInput) -> &'static str {
    match m {
        GuideModelInput::SecondaryStiffening => "secondary stiffening (axial end springs)",
        GuideModelInput::Linear => "linear (no axial restraint)",
    }
}

/// The settings the event was computed with.
fn settings_rows(r: &SimulationResult) -> Vec<(&'static str, String)> {
    let s = &r.settings;
    let shape = match s.guide_shape {
        GuideShape::Fourier { terms } => format!("Fourier series, {terms} terms"),
        GuideShape::Exact => "exact closed form".into(),
    };
    let integrator = match s.integrator {
        Integrator::Adaptive { tolerance } => {
            format!("adaptive Runge–Kutta–Nyström 6(4), local tolerance {}", num(tolerance))
        }
        Integrator::Newmark { time_step } => {
            format!("Newmark average acceleration (the thesis' UCTSTIFF), Δτ = {}", num(time_step))
        }
    };
    vec![
        ("Guide model", escape(guide_model(s.guide_model))),
        ("Guide shape", escape(&shape)),
        ("Integrator", escape(&integrator)),
        ("Bounds", escape(&format!("{} spans in contact, {} steps", num(s.max_spans), s.max_steps))),
    ]
}

/// The dimensionless summary with SI beside it: (quantity, dimensionless, SI, SI unit,
/// where dimensionless, where SI).
fn summary_rows(r: &SimulationResult) -> Vec<Vec<String>> {
    let s = &r.summary;
    let si = r.summary_si.as_ref();
    let at = |l: &Location| format!("τ = {}, ξ = {}", num(l.tau), num(l.xi));
    let at_si = |l: &LocationSi| format!("t = {} s, x = {} m", num(l.time_s), num(l.position_m));
    let l = &s.locations;
    let mut rows = vec![
        vec![
            "Rebound position".into(),
            num(s.rebound_position),
            si.map_or("—".into(), |v| num(v.rebound_position_m)),
            "m".into(),
            "spans above the bunton below the impact".into(),
        ],
        vec![
            "Contact time".into(),
            num(s.contact_time),
            si.map_or("—".into(), |v| num(v.contact_time_s)),
            "s".into(),
            String::new(),
        ],
        vec![
            "Rebound velocity".into(),
            num(s.rebound_velocity),
            si.map_or("—".into(), |v| num(v.rebound_velocity_m_s)),
            "m/s".into(),
            "positive away from the guide".into(),
        ],
        vec![
            "Rebound / impact velocity".into(),
            num(s.rebound_velocity_ratio),
            num(s.rebound_velocity_ratio),
            "–".into(),
            if s.rebound_velocity_ratio > 1.0 { "> 1: catapulted".into() } else { String::new() },
        ],
    ];
    /// Quantity, dimensionless value, SI value, SI unit, where, where in SI.
    type Maximum<'a> = (&'a str, f64, Option<f64>, &'a str, &'a Location, Option<&'a LocationSi>);
    let maxima: [Maximum<'_>; 5] = [
        (
            "Max displacement",
            s.max_displacement,
            si.map(|v| v.max_displacement_m),
            "m",
            &l.max_displacement,
            si.map(|v| &v.locations.max_displacement),
        ),
        (
            "Max skip force",
            s.max_skip_force,
            si.map(|v| v.max_skip_force_n),
            "N",
            &l.max_skip_force,
            si.map(|v| &v.locations.max_skip_force),
        ),
        (
            "Max bunton force",
            s.max_bunton_force,
            si.map(|v| v.max_bunton_force_n),
            "N",
            &l.max_bunton_force,
            si.map(|v| &v.locations.max_bunton_force),
        ),
        (
            "Max bending moment",
            s.max_bending_moment,
            si.map(|v| v.max_bending_moment_n_m),
            "N·m",
            &l.max_bending_moment,
            si.map(|v| &v.locations.max_bending_moment),
        ),
        (
            "Max axial tension",
            s.max_axial_tension,
            si.map(|v| v.max_axial_tension_n),
            "N",
            &l.max_axial_tension,
            si.map(|v| &v.locations.max_axial_tension),
        ),
    ];
    for (name, value, value_si, unit, loc, loc_si) in maxima {
        let mut place = at(loc);
        if let Some(ls) = loc_si {
            place = format!("{place}; {}", at_si(ls));
        }
        rows.push(vec![name.into(), num(value), opt(value_si), unit.into(), place]);
    }
    rows
}

/// A quantity to plot: SI column with its display factor and unit, or the dimensionless one.
struct Quantity<'a> {
    name: &'static str,
    /// The name on the axis, where `name` is too long for it (the axis holds ~30 characters
    /// at the print size of `report::plot`); `name` otherwise.
    axis_name: Option<&'static str>,
    thesis: &'static str,
    series: Vec<(&'static str, Vec<f64>)>,
    unit: &'a str,
}

/// The abscissae of the history plots: position (with its label and the buntons on it) and
/// time (with its label).
struct Axes<'a> {
    position: &'a [f64],
    position_label: String,
    buntons: Vec<f64>,
    time: Vec<f64>,
    time_label: String,
}

/// The figures of the histories: each quantity against position and against time (thesis
/// figs 3.3–3.6), in SI with engineering units when the case was physical.
fn history_figures<'a>(
    h: &'a History,
    si: Option<&'a HistorySi>,
    span_m: Option<f64>,
) -> (Vec<Quantity<'a>>, Axes<'a>) {
    let scaled = |c: &[f64], k: f64| c.iter().map(|v| v * k).collect::<Vec<f64>>();
    match si {
        Some(s) => {
            let quantities = vec![
                Quantity {
                    name: "Corner displacement",
                    axis_name: None,
                    thesis: "fig. 3.3",
                    series: vec![("", scaled(&s.displacement_m, 1e3))],
                    unit: "mm",
                },
                Quantity {
                    name: "Skip (contact) force",
                    axis_name: None,
                    thesis: "fig. 3.4",
                    series: vec![("", scaled(&s.skip_force_n, 1e-3))],
                    unit: "kN",
                },
                Quantity {
                    name: "Bunton forces",
                    axis_name: None,
                    thesis: "fig. 3.5",
                    series: vec![
                        ("below", scaled(&s.bunton_force_below_n, 1e-3)),
                        ("above", scaled(&s.bunton_force_above_n, 1e-3)),
                    ],
                    unit: "kN",
                },
                Quantity {
                    name: "Bending moment at the load point",
                    axis_name: Some("Bending moment"),
                    thesis: "fig. 3.6",
                    series: vec![("", scaled(&s.bending_moment_n_m, 1e-3))],
                    unit: "kN·m",
                },
                Quantity {
                    name: "Induced axial tension",
                    axis_name: None,
                    thesis: "secondary stiffening",
                    series: vec![("", scaled(&s.axial_tension_n, 1e-3))],
                    unit: "kN",
                },
            ];
            let span = span_m.unwrap_or(1.0);
            let top = s.position_m.iter().copied().fold(0.0_f64, f64::max);
            let buntons = (1..=((top / span).floor() as usize).min(200)).map(|k| k as f64 * span).collect();
            (
                quantities,
                Axes {
                    position: &s.position_m,
                    position_label: "height above the bunton below the impact, m".into(),
                    buntons,
                    time: scaled(&s.time_s, 1e3),
                    time_label: "time after impact, ms".into(),
                },
            )
        }
        None => {
            let quantities = vec![
                Quantity {
                    name: "Corner displacement Y",
                    axis_name: None,
                    thesis: "fig. 3.3",
                    series: vec![("", h.displacement.clone())],
                    unit: "–",
                },
                Quantity {
                    name: "Skip force T̄",
                    axis_name: None,
                    thesis: "fig. 3.4",
                    series: vec![("", h.skip_force.clone())],
                    unit: "–",
                },
                Quantity {
                    name: "Bunton forces",
                    axis_name: None,
                    thesis: "fig. 3.5",
                    series: vec![
                        ("below", h.bunton_force_below.clone()),
                        ("above", h.bunton_force_above.clone()),
                    ],
                    unit: "–",
                },
                Quantity {
                    name: "Bending moment M̄",
                    axis_name: None,
                    thesis: "fig. 3.6",
                    series: vec![("", h.bending_moment.clone())],
                    unit: "–",
                },
                Quantity {
                    name: "Induced axial tension q",
                    axis_name: None,
                    thesis: "secondary stiffening",
                    series: vec![("", h.axial_tension.clone())],
                    unit: "N/P_cr",
                },
            ];
            let top = h.xi.iter().copied().fold(0.0_f64, f64::max);
            let buntons = (1..=(top.floor() as usize).min(200)).map(|k| k as f64).collect();
            (
                quantities,
                Axes {
                    position: &h.xi,
                    position_label: "position ξ, spans above the bunton below".into(),
                    buntons,
                    time: h.tau.clone(),
                    time_label: "τ".into(),
                },
            )
        }
    }
}

/// The report of one simulation result, dated `generated` (e.g. [`super::utc_date`]).
pub fn simulation(r: &SimulationResult, generated: &str) -> String {
    let physical = r.scales.is_some();
    let subtitle = if physical {
        "One slamming event of a skip on its guide — physical case (SI)"
    } else {
        "One slamming event of a skip on its guide — dimensionless case"
    };
    let mut page = Page::new("Slamming event report", subtitle, &r.id, &r.engine_version, generated);

    page.h2("Inputs");
    match r.inputs.as_ref().and_then(|c| c.physical.as_ref()) {
        Some(p) => {
            page.table(
                &["Input", "Member", "Value", "Unit"],
                &[false, false, true, false],
                &physical_rows(p),
            );
        }
        None if r.inputs.is_some() => {
            page.note("The case was given by its dimensionless parameters (below).");
        }
        None => page.note(
            "The inputs as given are not part of this result document; the dimensionless parameters, \
             settings and scales below define the case completely.",
        ),
    }
    let mut settings = settings_rows(r);
    if let Some(h) = &r.history {
        settings.push(("Histories", escape(&format!("{} points", h.tau.len()))));
    } else {
        settings.push(("Histories", "none requested (summary only)".into()));
    }
    page.meta_table(&settings);

    page.h2("Dimensionless parameters");
    let d = &r.parameters;
    page.table(
        &["Parameter", "Value", "Meaning"],
        &[false, true, false],
        &[
            vec!["r".into(), num(d.r), "bunton to guide stiffness k_b/k_g".into()],
            vec![
                "k̄".into(),
                opt(d.k_bar),
                "guide axial stiffness to end springs EA/(k_a·l); — : no axial springs".into(),
            ],
            vec!["p".into(), num(d.p), "axial compression P/P_cr".into()],
            vec!["V̄s".into(), num(d.v_bar), "hoisting speed v_s/(ω·l)".into()],
            vec!["ξ₀".into(), num(d.xi0), "impact position, spans above the bunton below".into()],
            vec!["Ẏ₀".into(), num(d.y_dot0), "impact velocity (u₀/ω)·√(A/I)".into()],
        ],
    );
    if let Some(s) = &r.scales {
        page.h3("Scales (SI)");
        page.table(
            &["Scale", "Value", "Unit"],
            &[false, true, false],
            &[
                vec!["Natural frequency ω = √(k_g/m_e)".into(), num(s.omega_rad_s), "rad/s".into()],
                vec!["Time 1/ω".into(), num(s.time_s), "s".into()],
                vec!["Length √(I/A)".into(), num(s.length_m), "m".into()],
                vec!["Velocity ω·√(I/A)".into(), num(s.velocity_m_s), "m/s".into()],
                vec!["Force k_g·√(I/A)".into(), num(s.force_n), "N".into()],
                vec!["Moment l·k_g·√(I/A)".into(), num(s.moment_n_m), "N·m".into()],
                vec!["Euler load π²EI/l²".into(), num(s.euler_load_n), "N".into()],
                vec!["Midspan stiffness used k_g".into(), num(s.midspan_stiffness_n_per_m), "N/m".into()],
                vec!["Effective mass m_e".into(), num(s.effective_mass_kg), "kg".into()],
                vec!["Span l".into(), num(s.span_m), "m".into()],
            ],
        );
    }

    page.h2("Results");
    page.table(
        &["Quantity", "Dimensionless", "SI", "Unit", "Where / note"],
        &[false, true, true, false, false],
        &summary_rows(r),
    );

    page.h2("Accuracy achieved");
    let a = &r.accuracy;
    page.meta_table(&[
        ("Method", escape(&a.method)),
        (
            "Estimated relative error",
            match a.estimated_relative_error {
                Some(e) => {
                    escape(&format!("{} (the integrator's own estimate on the summary values)", num(e)))
                }
                None => "not estimated: fixed-step Newmark, O(Δτ²), about 1–2 % on peaks at Δτ = 0.01".into(),
            },
        ),
        (
            "Maxima and separation",
            if a.located_between_steps {
                "located between steps (interpolant, Newton/Brent)".into()
            } else {
                "sampled at steps (as the thesis)".into()
            },
        ),
        (
            "Effort",
            escape(&format!(
                "{} steps accepted, {} rejected, {} force-law evaluations",
                a.steps, a.rejected_steps, a.force_evaluations
            )),
        ),
    ]);
    if !r.warnings.is_empty() {
        page.h3("Warnings");
        page.list(&r.warnings);
    }

    page.h2("Model and assumptions");
    page.list(&super::model_lines());

    page.raw("<section class=\"plots\">\n");
    page.h2("Histories over the contact");
    match &r.history {
        Some(h) if h.tau.len() >= 2 => {
            let (quantities, axes) = history_figures(h, r.history_si.as_ref(), r.scales.map(|s| s.span_m));
            let Axes { position, position_label, buntons, time, time_label } = axes;
            let mut plots = Vec::new();
            for q in &quantities {
                let label = |suffix: &str| {
                    if suffix.is_empty() {
                        String::new()
                    } else {
                        format!("bunton {suffix}")
                    }
                };
                let y_label = format!("{}, {}", q.axis_name.unwrap_or(q.name).to_lowercase(), q.unit);
                plots.push((
                    Plot {
                        title: format!("{} against position", q.name),
                        x_label: position_label.clone(),
                        y_label: y_label.clone(),
                        series: q
                            .series
                            .iter()
                            .map(|(s, y)| Series { label: label(s), x: position, y: y.clone() })
                            .collect(),
                        markers: buntons.clone(),
                        ..Default::default()
                    },
                    format!("{} against position (thesis {}); dashed: buntons.", q.name, q.thesis),
                ));
                plots.push((
                    Plot {
                        title: format!("{} against time", q.name),
                        x_label: time_label.clone(),
                        y_label,
                        series: q
                            .series
                            .iter()
                            .map(|(s, y)| Series { label: label(s), x: &time, y: y.clone() })
                            .collect(),
                        markers: Vec::new(),
                        ..Default::default()
                    },
                    format!("{} against time (thesis {}).", q.name, q.thesis),
                ));
            }
            page.figures(&plots);
        }
        _ => page.note(
            "No histories in this result (the case asked for `history.points: 0`): POST the case \
             with histories to get the plots.",
        ),
    }
    page.raw("</section>\n");
    page.finish(&r.id, &r.engine_version, generated)
}
