//! The sustained-slamming result document: the contact table's CSV, envelopes consistent with
//! the table, the regime's statistics, and a JSON round trip to the bit.

mod sustained_support;

use serde_json::json;
use shaftslam::sustained::{simulate, SustainedResult};
use sustained_support::{datum_json, normalised};

fn result() -> SustainedResult {
    let mut document = datum_json("rigid_skip", 0.3, 0.01, 12.0);
    document["misalignment"] = json!({ "rms_m": 0.002, "seed": 4 });
    document["history"] = json!({ "points": 400 });
    simulate(&normalised(document), &|_| true).unwrap()
}

#[test]
fn the_contact_csv_has_the_contract_columns_and_one_line_per_contact() {
    let r = result();
    let csv = r.contacts_csv();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "guide,plate,start_height_m,end_height_m,span,impact_velocity_m_s,rebound_velocity_m_s,max_skip_force_n,\
         max_bunton_force_n,bunton_level,max_bending_moment_n_m,max_penetration_m,contact_time_s,ended"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), r.contacts.len());
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row[0], r.contacts.guide[i]);
        assert_eq!(row[1], r.contacts.plate[i]);
        // Shortest round-trip form: reading the cell back gives the same number.
        assert_eq!(row[7].parse::<f64>().unwrap(), r.contacts.max_skip_force_n[i]);
        assert_eq!(row[9].parse::<i64>().unwrap(), r.contacts.bunton_level[i]);
    }
}

#[test]
fn envelopes_and_summary_agree_with_the_contact_table() {
    let r = result();
    let c = &r.contacts;
    let table_max = |v: &[f64]| v.iter().copied().fold(0.0f64, f64::max);
    let e = &r.envelopes;
    assert_eq!(table_max(&e.buntons.max_bunton_force_n), table_max(&c.max_bunton_force_n));
    assert_eq!(table_max(&e.spans.max_bending_moment_n_m), table_max(&c.max_bending_moment_n_m));
    assert_eq!(r.summary.max_bunton_force_n, table_max(&c.max_bunton_force_n));
    // Each contact's largest bunton force is in its level's envelope of its guide.
    for i in 0..c.len() {
        let level = e.buntons.level.iter().position(|&k| k == c.bunton_level[i]).unwrap();
        let envelope = if c.guide[i] == "A" {
            &e.buntons.guide_a_max_bunton_force_n
        } else {
            &e.buntons.guide_b_max_bunton_force_n
        };
        assert!(envelope[level] >= c.max_bunton_force_n[i]);
        assert!(c.end_height_m[i] > c.start_height_m[i] && c.contact_time_s[i] > 0.0);
        assert!(c.max_bunton_force_n[i] <= c.max_skip_force_n[i] * (1.0 + 1e-12));
    }
    // The regime's statistics are those of its own energies.
    let g = &r.regime;
    // One energy per contact that ended (those cut at the run's end have no "after").
    let ended = c.ended.iter().filter(|e| **e).count();
    assert!(ended < c.len(), "the 12-span run ends in contact");
    assert_eq!(g.kinetic_energy_j.len(), ended);
    assert_eq!(g.max_j, table_max(&g.kinetic_energy_j));
    assert!(["decaying", "bounded", "growing"].contains(&g.classification.as_str()));
    assert!(g.criterion.contains("last half"));
    // One run's class is not a design statement where later contacts are not converged: it says so.
    assert!(
        g.criterion.contains("this one run's class") && g.criterion.contains("Monte Carlo"),
        "{}",
        g.criterion
    );
    assert_eq!(g.return_map.impact_velocity_m_s.len(), c.len() - 1);
    assert_eq!(g.return_map.next_impact_velocity_m_s[0], c.impact_velocity_m_s[1]);
    // Histories: columns of one length, forces only where a gap is closed.
    let h = r.history.as_ref().unwrap();
    assert_eq!(h.time_s.len(), 400);
    for (i, &force) in h.top_force_a_n.iter().enumerate() {
        if force > 0.0 {
            assert!(h.top_gap_a_m[i] < 1e-12, "a force across an open gap at {i}");
        }
    }
    assert_eq!(h.bottom_force_b_n.as_ref().unwrap().len(), 400);
}

#[test]
fn the_result_crosses_json_to_the_bit() {
    let r = result();
    let text = serde_json::to_string(&r).unwrap();
    let back: SustainedResult = serde_json::from_str(&text).unwrap();
    assert_eq!(back, r);
}

/// A run whose energy collapses within its first contacts (the corner at ζ = 3: ~370 J, then
/// 0.2, 0.03, 0.004 J) has fewer than 3 contacts in its last half: its trend is fitted over the
/// whole run, and it is decaying (engine 0.8.1 called it bounded; found by a review). A run
/// with too few contacts in all to fit stays bounded, and the criterion says which it fitted.
#[test]
fn a_run_whose_contacts_die_out_is_decaying() {
    let mut document = datum_json("corner", 0.0, 0.01, 100.0);
    document["contact_damping_ratio"] = 3.0.into();
    let r = simulate(&normalised(document), &|_| true).unwrap();
    let g = &r.regime;
    let last_half = g.end_height_m.iter().filter(|&&h| h >= 50.0 * 6.1).count();
    assert!(g.kinetic_energy_j.len() >= 3 && last_half < 3, "{:?}", g.end_height_m);
    assert!(g.kinetic_energy_j.last().unwrap() < &(1e-3 * g.kinetic_energy_j[0]));
    assert_eq!(g.classification, "decaying", "{}", g.criterion);
    assert!(g.criterion.contains("over the whole run"), "{}", g.criterion);
    // One contact in all (free play far beyond the run): nothing to fit.
    let alone = simulate(&normalised(datum_json("corner", 0.0, 1000.0, 10.0)), &|_| true).unwrap();
    assert!(alone.regime.kinetic_energy_j.len() < 3);
    assert_eq!(alone.regime.classification, "bounded", "{}", alone.regime.criterion);
}

#[test]
fn histories_too_coarse_for_the_contacts_say_so() {
    // 100 spans of the datum skip: contacts last ~1.5–3 m of height. 50 samples (one every
    // 12 m) pass between their peaks and the result warns; 4000 (one every 0.15 m) do not.
    let warned = |points: usize| {
        let mut document = datum_json("rigid_skip", 0.0, 0.01, 100.0);
        document["history"] = json!({ "points": points });
        let r = simulate(&normalised(document), &|_| true).unwrap();
        r.warnings.iter().any(|w| w.contains("history.points"))
    };
    assert!(warned(50));
    assert!(!warned(4000));
}

#[test]
fn a_run_beyond_small_deflections_says_so() {
    // The datum skip's penetrations reach 0.26 m (4 % of the span) in 100 spans and 1.1 m
    // (18 %) in 1000, far beyond the beam theory of the guide model: only the latter warns.
    let warned = |spans: f64| {
        let r = simulate(&normalised(datum_json("rigid_skip", 0.0, 0.01, spans)), &|_| true).unwrap();
        r.warnings.iter().any(|w| w.contains("small-deflection"))
    };
    assert!(!warned(100.0));
    assert!(warned(1000.0));
}

/// A result says what it is the result of: every choice that changes it is in its `inputs`
/// (a linear-guide run, its first guide and its guide shape were once absent, so that a
/// linear run's document and report read as the secondary-stiffening one's), and its report
/// prints them.
#[test]
fn the_inputs_name_every_choice_that_changes_the_result() {
    let mut document = datum_json("rigid_skip", 0.0, 0.01, 3.0);
    document["guide_model"] = "linear".into();
    document["first_impact_guide"] = "B".into();
    document["solver"] = json!({ "fourier_terms": 5 });
    let linear = simulate(&normalised(document), &|_| true).unwrap();
    let datum = simulate(&normalised(datum_json("rigid_skip", 0.0, 0.01, 3.0)), &|_| true).unwrap();
    let inputs = serde_json::to_value(&linear.inputs).unwrap();
    assert_eq!(inputs["guide_model"], "linear");
    assert_eq!(inputs["first_impact_guide"], "B");
    assert_eq!(inputs["guide_shape"], json!({ "kind": "fourier", "terms": 5 }));
    let datum_inputs = serde_json::to_value(&datum.inputs).unwrap();
    assert_eq!(datum_inputs["guide_model"], "secondary_stiffening");
    assert_eq!(datum_inputs["first_impact_guide"], "A");
    assert_eq!(datum_inputs["guide_shape"], json!({ "kind": "fourier", "terms": 3 }));

    let report = shaftslam::report::sustained(&linear, "2026-01-01");
    assert!(report.contains("linear (no axial restraint"), "the guide model row");
    assert!(report.contains("no secondary stiffening"), "the model's description follows the guide model");
    assert!(report.contains("top plate into guide B"));
    assert!(report.contains("Fourier series, 5 terms"));
    let datum_report = shaftslam::report::sustained(&datum, "2026-01-01");
    assert!(!datum_report.contains("no secondary stiffening"));
    assert!(!datum_report.contains('`'), "no Markdown in the printed text");
}

/// A run covers exactly its distance: the summary's hoisted distance is `spans × span` to the
/// bit (1000 spans of 6.1 m once read 6099.999999999999 m).
#[test]
fn the_hoisted_distance_is_the_distance_asked_for() {
    for spans in [3.0, 7.0, 1000.0] {
        let r = simulate(&normalised(datum_json("corner", 0.0, 0.01, spans)), &|_| true).unwrap();
        assert_eq!(r.summary.hoisted_distance_m, spans * 6.1);
    }
}

/// The report marks what belongs to a guide in that guide's colour in every plot, as the page
/// does: guide A green, guide B gold; the plates blue and red (the envelopes' dots had taken
/// the plates' colours). And its model notes point to the count of shared buntons where the
/// report has one.
#[test]
fn the_report_colours_each_guide_as_the_page_does() {
    let mut document = datum_json("rigid_skip", 0.0, 0.01, 3.0);
    document["history"] = json!({ "points": 400 });
    let r = simulate(&normalised(document), &|_| true).unwrap();
    assert!(r.contacts.guide.iter().any(|g| g == "A") && r.contacts.guide.iter().any(|g| g == "B"));
    let report = shaftslam::report::sustained(&r, "2026-01-01").to_lowercase();
    let (green, gold, blue, red) = ("#2e8b3a", "#b8860b", "#1f4e9c", "#c43c1c");
    // (A plot's title is drawn inside its SVG.)
    let figure = |title: &str| {
        let svgs: Vec<&str> = report.split("<svg").skip(1).map(|s| &s[..s.find("</svg>").unwrap()]).collect();
        let mut with_title = svgs.into_iter().filter(|svg| svg.contains(&title.to_lowercase()));
        let svg = with_title.next().unwrap_or_else(|| panic!("a figure titled {title}"));
        assert!(with_title.next().is_none(), "one figure titled {title}");
        svg
    };
    for title in ["Envelope per bunton level", "Largest bending moment per span"] {
        let svg = figure(title);
        assert!(svg.contains(green) && svg.contains(gold), "{title}: the guides' colours");
        assert!(!svg.contains(blue) && !svg.contains(red), "{title}: not the plates' colours");
    }
    assert!(report.contains("(counted under results)"));
}
