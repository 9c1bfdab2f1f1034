//! The reports of studies (`GET /v1/jobs/{id}/report`, `GET /v1/studies/{id}/report`):
//! families of curves per axial load ratio `p` (thesis chapter 4) and their tables.

use crate::case::{Integrator, Scales};
use crate::studies::{
    ImpactSweepResult, ParametricResult, StudyParameters, SummaryTable, SummaryTableSi, Target,
    WorstCaseResult,
};

use super::plot::{Plot, Series};
use super::{escape, num, opt, Page};

/// Rows shown in a table at most; the CSV representation has them all.
const MAX_TABLE_ROWS: usize = 1000;

/// A study's result document, of any kind.
#[derive(Debug, Clone)]
pub enum StudyDocument {
    /// `POST /v1/studies/impact-sweep`.
    ImpactSweep(ImpactSweepResult),
    /// `POST /v1/studies/worst-case`.
    WorstCase(WorstCaseResult),
    /// `POST /v1/studies/parametric`.
    Parametric(ParametricResult),
}

impl StudyDocument {
    /// The document in `json`, its kind told by its shape: only a parametric study has
    /// `parameter`, only a sweep `xi0_values`, only a worst-case search `search` besides
    /// those. `Err` when it is none of them.
    pub fn from_json(json: &[u8]) -> Result<Self, String> {
        #[derive(serde::Deserialize)]
        struct Shape {
            parameter: Option<serde::de::IgnoredAny>,
            xi0_values: Option<serde::de::IgnoredAny>,
            search: Option<serde::de::IgnoredAny>,
        }
        let shape: Shape = serde_json::from_slice(json).map_err(|e| format!("not a study result: {e}"))?;
        let parse = |e: serde_json::Error| format!("a study result does not parse: {e}");
        match (shape.parameter.is_some(), shape.xi0_values.is_some(), shape.search.is_some()) {
            (true, _, _) => serde_json::from_slice(json).map(StudyDocument::Parametric).map_err(parse),
            (false, true, _) => serde_json::from_slice(json).map(StudyDocument::ImpactSweep).map_err(parse),
            (false, false, true) => serde_json::from_slice(json).map(StudyDocument::WorstCase).map_err(parse),
            _ => Err("not a study result".into()),
        }
    }

    /// The study's id.
    pub fn id(&self) -> &str {
        match self {
            StudyDocument::ImpactSweep(r) => &r.id,
            StudyDocument::WorstCase(r) => &r.id,
            StudyDocument::Parametric(r) => &r.id,
        }
    }
}

fn target_name(t: Target) -> &'static str {
    match t {
        Target::BuntonForce => "bunton force",
        Target::ReboundVelocity => "rebound velocity",
        Target::SkipForce => "skip force",
        Target::BendingMoment => "bending moment",
        Target::Displacement => "displacement",
    }
}

/// Display factor and unit of a target's SI value.
fn target_si(t: Target) -> (f64, &'static str) {
    match t {
        Target::BuntonForce | Target::SkipForce => (1e-3, "kN"),
        Target::ReboundVelocity => (1.0, "m/s"),
        Target::BendingMoment => (1e-3, "kN·m"),
        Target::Displacement => (1e3, "mm"),
    }
}

/// Indices of the rows of each `p` of `p_values`, in order.
fn by_p(p_values: &[f64], p: &[f64]) -> Vec<(f64, Vec<usize>)> {
    p_values.iter().map(|&pv| (pv, (0..p.len()).filter(|&i| p[i] == pv).collect())).collect()
}

fn pick(column: &[f64], rows: &[usize], k: f64) -> Vec<f64> {
    rows.iter().map(|&i| column.get(i).copied().unwrap_or(f64::NAN) * k).collect()
}

/// What every study report shows first: the shared parameters, settings and scales.
fn common(
    page: &mut Page,
    parameters: Option<&StudyParameters>,
    p_values: &[f64],
    integrator: Integrator,
    scales: Option<&Scales>,
    events: usize,
) {
    page.h2("Inputs and derived parameters");
    let mut rows = Vec::new();
    if let Some(d) = parameters {
        rows.push(("r = k_b/k_g", escape(&num(d.r))));
        rows.push(("k̄ = EA/(k_a·l)", escape(&opt(d.k_bar))));
        rows.push(("V̄s = v_s/(ω·l)", escape(&num(d.v_bar))));
        rows.push(("Ẏ₀ = (u₀/ω)·√(A/I)", escape(&num(d.y_dot0))));
    }
    rows.push((
        "Axial load ratios p",
        escape(&p_values.iter().map(|&p| num(p)).collect::<Vec<_>>().join(", ")),
    ));
    let integrator = match integrator {
        Integrator::Adaptive { tolerance } => format!("adaptive RKN6(4), local tolerance {}", num(tolerance)),
        Integrator::Newmark { time_step } => format!("Newmark, Δτ = {}", num(time_step)),
    };
    rows.push(("Integrator", escape(&integrator)));
    rows.push(("Events computed", events.to_string()));
    if let Some(s) = scales {
        rows.push((
            "Scales",
            escape(&format!(
                "span {} m, effective mass {} kg, k_g {} N/m, ω {} rad/s, force scale {} N, Euler load {} N",
                num(s.span_m),
                num(s.effective_mass_kg),
                num(s.midspan_stiffness_n_per_m),
                num(s.omega_rad_s),
                num(s.force_n),
                num(s.euler_load_n)
            )),
        ));
    }
    page.meta_table(&rows);
}

/// The quantities of a summary table plotted and tabulated: label, display factor, unit, column.
fn quantities<'a>(
    t: &'a SummaryTable,
    si: Option<&'a SummaryTableSi>,
) -> Vec<(&'static str, f64, &'static str, &'a [f64])> {
    match si {
        Some(s) => vec![
            ("Rebound velocity", 1.0, "m/s", &s.rebound_velocity_m_s),
            ("Max bunton force", 1e-3, "kN", &s.max_bunton_force_n),
            ("Max skip force", 1e-3, "kN", &s.max_skip_force_n),
            ("Max bending moment", 1e-3, "kN·m", &s.max_bending_moment_n_m),
            ("Max displacement", 1e3, "mm", &s.max_displacement_m),
            ("Contact time", 1e3, "ms", &s.contact_time_s),
        ],
        None => vec![
            ("Rebound velocity", 1.0, "–", &t.rebound_velocity),
            ("Max bunton force", 1.0, "–", &t.max_bunton_force),
            ("Max skip force", 1.0, "–", &t.max_skip_force),
            ("Max bending moment", 1.0, "–", &t.max_bending_moment),
            ("Max displacement", 1.0, "–", &t.max_displacement),
            ("Contact time", 1.0, "–", &t.contact_time),
        ],
    }
}

fn truncated(page: &mut Page, rows: usize) {
    if rows > MAX_TABLE_ROWS {
        page.note(&format!(
            "The first {MAX_TABLE_ROWS} of {rows} rows; the CSV representation of the result has them all."
        ));
    }
}

fn sweep(page: &mut Page, r: &ImpactSweepResult) {
    common(page, Some(&r.parameters), &r.p_values, r.settings.integrator, r.scales.as_ref(), r.events);
    let q = quantities(&r.summary, r.summary_si.as_ref());
    let groups = by_p(&r.p_values, &r.p);
    page.raw("<section class=\"plots\">\n");
    page.h2("Families of curves over the impact position (thesis figs 4.1–4.11)");
    let xs: Vec<Vec<f64>> = groups.iter().map(|(_, rows)| pick(&r.xi0, rows, 1.0)).collect();
    let plots: Vec<(Plot<'_>, String)> = q
        .iter()
        .map(|(name, k, unit, column)| {
            (
                Plot {
                    title: format!("{name} against impact position"),
                    x_label: "impact position ξ₀, spans above the bunton below".into(),
                    y_label: format!("{}, {unit}", name.to_lowercase()),
                    series: groups
                        .iter()
                        .zip(&xs)
                        .map(|((p, rows), x)| Series {
                            label: format!("p = {}", num(*p)),
                            x,
                            y: pick(column, rows, *k),
                        })
                        .collect(),
                    markers: Vec::new(),
                    ..Default::default()
                },
                format!("{name} against the impact position, one curve per axial load ratio p."),
            )
        })
        .collect();
    page.figures(&plots);
    if let Some(a) = &r.amplification {
        let plot = Plot {
            title: "Bunton force amplification".into(),
            x_label: "impact position ξ₀".into(),
            y_label: "max bunton force / at p = 0".into(),
            series: groups
                .iter()
                .zip(&xs)
                .map(|((p, rows), x)| Series {
                    label: format!("p = {}", num(*p)),
                    x,
                    y: pick(&a.max_bunton_force, rows, 1.0),
                })
                .collect(),
            markers: Vec::new(),
            ..Default::default()
        };
        page.figures(&[(
            plot,
            "Amplification of the bunton force by the axial load (thesis tables 4.1–4.5).".into(),
        )]);
    }
    page.raw("</section>\n");
    page.h2("Table");
    let mut head = vec!["p".to_string(), "ξ₀".to_string()];
    head.extend(q.iter().map(|(name, _, unit, _)| format!("{name}, {unit}")));
    let head: Vec<&str> = head.iter().map(String::as_str).collect();
    let rows: Vec<Vec<String>> = (0..r.p.len().min(MAX_TABLE_ROWS))
        .map(|i| {
            let mut row = vec![num(r.p[i]), num(r.xi0[i])];
            row.extend(q.iter().map(|(_, k, _, c)| num(c.get(i).copied().unwrap_or(f64::NAN) * k)));
            row
        })
        .collect();
    page.table(&head, &[true; 8], &rows);
    truncated(page, r.p.len());
    if r.comparison.is_some() {
        page.note("The result also holds a comparison with the linear guide (see its JSON or CSV).");
    }
}

fn worst_case(page: &mut Page, r: &WorstCaseResult) {
    common(page, Some(&r.parameters), &r.p_values, r.settings.integrator, r.scales.as_ref(), r.events);
    page.note(&format!(
        "Each worst impact position: a scan of {} points over one span, then Brent refinement of the best {} \
         local maxima to within {} in ξ₀.",
        r.search.scan_points,
        r.search.refine,
        num(r.search.tolerance)
    ));
    let si = r.value_si.as_ref();
    if r.p_values.len() >= 2 {
        page.raw("<section class=\"plots\">\n");
        page.h2("Worst cases against the axial load ratio");
        let mut plots = Vec::new();
        for &t in &r.targets {
            let rows: Vec<usize> = (0..r.target.len()).filter(|&i| r.target[i] == t).collect();
            let p: Vec<f64> = pick(&r.p, &rows, 1.0);
            let (k, unit) = if si.is_some() { target_si(t) } else { (1.0, "–") };
            let values = pick(si.unwrap_or(&r.value), &rows, k);
            plots.push((p, values, pick(&r.xi0, &rows, 1.0), t, unit));
        }
        let figures: Vec<(Plot<'_>, String)> = plots
            .iter()
            .flat_map(|(p, values, xi0, t, unit)| {
                [
                    (
                        Plot {
                            title: format!("Worst {}", target_name(*t)),
                            x_label: "axial load ratio p".into(),
                            y_label: format!("max {}, {unit}", target_name(*t)),
                            series: vec![Series { label: String::new(), x: p, y: values.clone() }],
                            markers: Vec::new(),
                            ..Default::default()
                        },
                        format!("Largest {} over all impact positions against p.", target_name(*t)),
                    ),
                    (
                        Plot {
                            title: format!("Worst impact position, {}", target_name(*t)),
                            x_label: "axial load ratio p".into(),
                            y_label: "ξ₀".into(),
                            series: vec![Series { label: String::new(), x: p, y: xi0.clone() }],
                            markers: Vec::new(),
                            ..Default::default()
                        },
                        format!("Impact position of the largest {} against p.", target_name(*t)),
                    ),
                ]
            })
            .collect();
        page.figures(&figures);
        page.raw("</section>\n");
    }
    page.h2("Worst cases");
    let rows: Vec<Vec<String>> = (0..r.p.len().min(MAX_TABLE_ROWS))
        .map(|i| {
            let t = r.target[i];
            let (k, unit) = target_si(t);
            vec![
                target_name(t).into(),
                num(r.p[i]),
                num(r.xi0[i]),
                num(r.value[i]),
                si.map_or("—".into(), |v| format!("{} {unit}", num(v[i] * k))),
                if r.converged[i] { "yes".into() } else { "no".into() },
                r.amplification.as_ref().map_or("—".into(), |a| num(a[i])),
            ]
        })
        .collect();
    page.table(
        &["Target", "p", "worst ξ₀", "value (dimensionless)", "value (SI)", "converged", "amplification"],
        &[false, true, true, true, true, false, true],
        &rows,
    );
    truncated(page, r.p.len());
}

fn parametric(page: &mut Page, r: &ParametricResult) {
    common(page, None, &r.p_values, r.settings.integrator, None, r.events);
    let name = r.parameter.name();
    page.note(&format!(
        "Parameter varied: {name}, {} values from {} to {}; each point at its worst impact position.",
        r.parameter_values.len(),
        opt(r.parameter_values.first().copied()),
        opt(r.parameter_values.last().copied())
    ));
    page.raw("<section class=\"plots\">\n");
    page.h2("Families of curves over the parameter (thesis figs 4.20–4.31)");
    let groups = by_p(&r.p_values, &r.p);
    let mut data = Vec::new();
    for &t in &r.targets {
        let (k, unit) = target_si(t);
        let curves: Vec<(f64, Vec<f64>, Vec<f64>)> = groups
            .iter()
            .map(|(p, rows)| {
                let rows: Vec<usize> = rows.iter().copied().filter(|&i| r.target[i] == t).collect();
                (*p, pick(&r.parameter_value, &rows, 1.0), pick(&r.value_si, &rows, k))
            })
            .collect();
        data.push((t, unit, curves));
    }
    let figures: Vec<(Plot<'_>, String)> = data
        .iter()
        .map(|(t, unit, curves)| {
            (
                Plot {
                    title: format!("Worst {} against {name}", target_name(*t)),
                    x_label: name.to_string(),
                    y_label: format!("max {}, {unit}", target_name(*t)),
                    series: curves
                        .iter()
                        .map(|(p, x, y)| Series { label: format!("p = {}", num(*p)), x, y: y.clone() })
                        .collect(),
                    markers: Vec::new(),
                    ..Default::default()
                },
                format!("Largest {} over all impact positions, one curve per p.", target_name(*t)),
            )
        })
        .collect();
    page.figures(&figures);
    page.raw("</section>\n");
    page.h2("Table");
    let rows: Vec<Vec<String>> = (0..r.p.len().min(MAX_TABLE_ROWS))
        .map(|i| {
            let t = r.target[i];
            let (k, unit) = target_si(t);
            vec![
                num(r.parameter_value[i]),
                num(r.p[i]),
                target_name(t).into(),
                num(r.xi0[i]),
                num(r.value[i]),
                format!("{} {unit}", num(r.value_si[i] * k)),
                if r.converged[i] { "yes".into() } else { "no".into() },
            ]
        })
        .collect();
    page.table(
        &[name, "p", "target", "worst ξ₀", "value (dimensionless)", "value (SI)", "converged"],
        &[true, true, false, true, true, true, false],
        &rows,
    );
    truncated(page, r.p.len());
}

/// The report of a study's result, dated `generated`.
pub fn study(doc: &StudyDocument, generated: &str) -> String {
    let (title, subtitle, engine_version, warnings) = match doc {
        StudyDocument::ImpactSweep(r) => (
            "Impact-position sweep report",
            "Every summary over a grid of impact positions, for a family of axial load ratios",
            &r.engine_version,
            &r.warnings,
        ),
        StudyDocument::WorstCase(r) => (
            "Worst-case report",
            "The impact position maximising each target, for a family of axial load ratios",
            &r.engine_version,
            &r.warnings,
        ),
        StudyDocument::Parametric(r) => (
            "Parametric study report",
            "One physical parameter over a range, each point at its worst impact position",
            &r.engine_version,
            &r.warnings,
        ),
    };
    let mut page = Page::new(title, subtitle, doc.id(), engine_version, generated);
    match doc {
        StudyDocument::ImpactSweep(r) => sweep(&mut page, r),
        StudyDocument::WorstCase(r) => worst_case(&mut page, r),
        StudyDocument::Parametric(r) => parametric(&mut page, r),
    }
    if !warnings.is_empty() {
        page.h3("Warnings");
        page.list(warnings);
    }
    page.h2("Model and assumptions");
    page.list(&super::model_lines());
    page.note(
        "Accuracy: every event is converged as a single case is (adaptive method: summary values \
         within about 1e-6 relative at the default tolerance); worst-case positions are refined to \
         the stated tolerance.",
    );
    page.finish(doc.id(), engine_version, generated)
}
