//! Regenerates the plots of docs/sustained-slamming.md (docs/sustained/*.svg): three runs of
//! the datum skip (`cases/datum-skip.json`, 100 spans) through the library, each figure taken
//! from the run's printable report as it is drawn there (the same plots as the front-end's
//! sustained page), with the SVG namespace a standalone file needs.
//!
//! `cargo run --release --example sustained_plots [-- OUT_DIR]` (default `docs/sustained`).
//! Prints each run's contacts, largest bunton force and regime, the figures the write-up quotes.
use shaftslam::sustained::{simulate, SustainedLimits, SustainedRequest};

/// One run of the write-up: the file-name prefix, what changes in the datum document, and the
/// report figures (by title) it shows under which names.
struct Plotted {
    prefix: &'static str,
    changes: serde_json::Value,
    figures: &'static [(&'static str, &'static str)],
}

fn main() {
    let out = std::env::args().nth(1).unwrap_or_else(|| "docs/sustained".to_string());
    let runs = [
        Plotted {
            prefix: "undamped-p0",
            changes: serde_json::json!({}),
            figures: &[
                ("Plates' paths against height", "paths"),
                ("Plates across the free play", "free-play"),
                ("Envelope per bunton level", "buntons"),
                ("Return map", "return-map"),
                ("Lateral kinetic energy after each contact", "energy"),
            ],
        },
        Plotted {
            prefix: "damped-p0",
            changes: serde_json::json!({ "contact_damping_ratio": 0.05 }),
            figures: &[("Return map", "return-map"), ("Lateral kinetic energy after each contact", "energy")],
        },
        Plotted {
            prefix: "undamped-p09",
            // The write-up shows the run at 1e-11: at p = 0.9 the motion is not converged at
            // the default tolerance (see its "How far one run can be trusted").
            changes: serde_json::json!({ "physical": { "axial_load_ratio": 0.9 }, "solver": { "tolerance": 1e-11 } }),
            figures: &[("Return map", "return-map"), ("Lateral kinetic energy after each contact", "energy")],
        },
    ];
    for plotted in &runs {
        let mut document: serde_json::Value =
            serde_json::from_str(include_str!("../cases/datum-skip.json")).expect("the datum skip parses");
        merge(&mut document, &plotted.changes);
        let request: SustainedRequest = serde_json::from_value(document).expect("a sustained request");
        let case = request.normalise(&SustainedLimits::default()).expect("a valid request");
        let result = simulate(&case, &|_| true).expect("the run finishes");
        println!(
            "{}: {} contacts, largest bunton force {:.0} kN, {}",
            plotted.prefix,
            result.summary.contacts,
            result.summary.max_bunton_force_n * 1e-3,
            result.regime.classification
        );
        let report = shaftslam::report::sustained(&result, "");
        for (title, name) in plotted.figures {
            let svg = figure(&report, title).unwrap_or_else(|| panic!("the report has no figure {title:?}"));
            let path = format!("{out}/{}-{name}.svg", plotted.prefix);
            std::fs::write(&path, svg).unwrap_or_else(|e| panic!("writing {path}: {e}"));
            println!("  {path}");
        }
    }
}

/// `changes` merged into `document`, objects key by key.
fn merge(document: &mut serde_json::Value, changes: &serde_json::Value) {
    match (document, changes) {
        (serde_json::Value::Object(into), serde_json::Value::Object(from)) => {
            for (key, value) in from {
                merge(into.entry(key.clone()).or_insert(serde_json::Value::Null), value);
            }
        }
        (into, from) => *into = from.clone(),
    }
}

/// The `<svg>` of the report's figure whose title is `title`, as a standalone SVG file.
fn figure(report: &str, title: &str) -> Option<String> {
    let mut rest = report;
    while let Some(start) = rest.find("<svg") {
        let end = rest[start..].find("</svg>")? + start + "</svg>".len();
        let svg = &rest[start..end];
        // (plotters writes a text element's content on a line of its own, XML-escaped)
        if svg.lines().any(|line| line.trim().replace("&apos;", "'").replace("&amp;", "&") == title) {
            let svg = if svg.contains("xmlns=") {
                svg.to_string()
            } else {
                svg.replacen("<svg", "<svg xmlns=\"http://www.w3.org/2000/svg\"", 1)
            };
            return Some(svg + "\n");
        }
        rest = &rest[end..];
    }
    None
}
