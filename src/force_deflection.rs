//! The static force–deflection request and response (thesis figs 3.7–3.8).
//!
//! For one guide and load position it returns the curves of the three guide models the thesis
//! compares: secondary stiffening (when axial springs are given), linear, and linear with
//! SDRC's continuity factor. All are expressed in the units of the *base* guide (without the
//! factor), so they can be plotted on one set of axes.

use serde::{Deserialize, Serialize};
use serde_json::json;
use utoipa::ToSchema;

use crate::case::{
    check_derived, check_dimensionless, physical_blame, reduce_structure, DimensionlessParameters,
    FourierTermsInput, InvalidCase, Limits, PhysicalInput, Problems,
};
use crate::engine::{self, domain, force, ForceLaw, GuideSeries};

/// The guide in dimensionless form: only what the static curve needs.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GuideDimensionless {
    /// Bunton to guide stiffness `k_b/k_g`; 1e-6 ≤ r ≤ 1e6.
    #[schema(example = 61.663, minimum = 1e-6, maximum = 1e6)]
    pub r: Option<f64>,
    /// `EA/(k_a l)`; 0 < k_bar ≤ 1e12; `null` or absent: no axial springs.
    #[schema(example = 4.812, exclusive_minimum = 0.0, maximum = 1e12)]
    pub k_bar: Option<f64>,
    /// Axial compression ratio; −100 ≤ p < 1.
    #[schema(example = 0.5, minimum = -100.0, exclusive_maximum = 1.0)]
    pub p: Option<f64>,
}

/// A request for the static curves at one load position.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"dimensionless": {"r": 61.663, "k_bar": 4.812, "p": 0.5}, "xi": 0.5, "max_displacement": 5.0, "points": 51}))]
pub struct ForceDeflectionRequest {
    /// The guide, dimensionless. Exactly one of `dimensionless` or `physical`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dimensionless: Option<GuideDimensionless>,
    /// The guide, physical: the structural fields of a physical case (span, E, A, I or
    /// midspan stiffness, buntons, axial springs, axial load); skip and speed fields, if
    /// present, are ignored.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub physical: Option<PhysicalInput>,
    /// Load position within the span, 0 ≤ xi ≤ 1 (default 0.5, midspan, as the thesis).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 0.5, minimum = 0.0, maximum = 1.0)]
    pub xi: Option<f64>,
    /// Largest dimensionless displacement of the curve (default 5; 0 < Y ≤ 1e4).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 5.0, exclusive_minimum = 0.0, maximum = 1e4)]
    pub max_displacement: Option<f64>,
    /// Number of points on each curve (default 51; 2 ≤ points ≤ 10 000).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 51, minimum = 2, maximum = 10000)]
    pub points: Option<u64>,
    /// Fourier terms or `"exact"` (default 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<FourierTermsInput>)]
    pub fourier_terms: Option<FourierTermsInput>,
    /// Continuity factor of the third curve (default 1.9, SDRC's; 1 ≤ f ≤ 10).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 1.9, minimum = 1.0, maximum = 10.0)]
    pub continuity_factor: Option<f64>,
}

/// One guide model's static curve, columnar.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ForceDeflectionSeries {
    /// `secondary_stiffening`, `linear` or `linear_continuity`.
    pub model: String,
    /// The continuity factor of this curve (1 except for `linear_continuity`).
    pub continuity_factor: f64,
    /// Dimensionless displacement `Y` of the load point.
    pub displacement: Vec<f64>,
    /// Dimensionless force `T̄` (base-guide force scale).
    pub force: Vec<f64>,
    /// Induced axial tension ratio `q`.
    pub axial_tension: Vec<f64>,
    /// Tangent stiffness `dT̄/dY`.
    pub stiffness: Vec<f64>,
    /// Displacement, m (physical requests only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub displacement_m: Option<Vec<f64>>,
    /// Force, N (physical requests only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub force_n: Option<Vec<f64>>,
}

/// The static curves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ForceDeflectionCurve {
    /// Load position.
    pub xi: f64,
    /// Axial compression ratio.
    pub p: f64,
    /// One curve per guide model.
    pub curves: Vec<ForceDeflectionSeries>,
}

/// Computes the static curves of `request`.
pub fn force_deflection(
    request: &ForceDeflectionRequest,
    limits: &Limits,
) -> Result<ForceDeflectionCurve, InvalidCase> {
    let mut problems = Problems::default();
    // (r, k_bar, p) and, for physical requests, (length scale, force scale).
    let structure = match (&request.dimensionless, &request.physical) {
        (Some(d), None) => {
            let any = |_: f64| true;
            let r = problems.number("/dimensionless/r", d.r, any, "1e-6 ≤ r ≤ 1e6");
            let k_bar = problems.optional("/dimensionless/k_bar", d.k_bar, any, "0 < k_bar ≤ 1e12, or null");
            let p = problems.number("/dimensionless/p", d.p, any, "-100 ≤ p < 1");
            match (r, k_bar, p) {
                (Some(r), Some(k_bar), Some(p)) => Some((r, k_bar, p, None, None)),
                _ => None,
            }
        }
        (None, Some(physical)) => reduce_structure(physical, "/physical", &mut problems).map(|s| {
            // Curves are in base-guide units: undo the factor the case reduction applied to r.
            let base_stiffness = s.midspan_stiffness / s.continuity_factor;
            let length = (s.second_moment / s.area).sqrt();
            // (Only r, k_bar and p are checked: the dynamic parameters' blames are never met.)
            let blame = physical_blame("/physical", &s, 1.0, 1.0, 0.5, "/physical".into());
            (s.r * s.continuity_factor, s.k_bar, s.p, Some((length, base_stiffness * length)), Some(blame))
        }),
        (Some(_), Some(_)) => {
            problems.push(
                "/physical",
                serde_json::Value::Null,
                "exactly one of dimensionless or physical",
                "both given",
            );
            None
        }
        (None, None) => {
            problems.push(
                "/dimensionless",
                serde_json::Value::Null,
                "exactly one of dimensionless or physical",
                "required",
            );
            None
        }
    };
    if let Some((r, k_bar, p, _, blame)) = &structure {
        // Reuse the case domain check with harmless placeholders for the dynamic parameters.
        let probe =
            DimensionlessParameters { r: *r, k_bar: *k_bar, p: *p, v_bar: 0.3, xi0: 0.5, y_dot0: 1.0 };
        match blame {
            Some(blame) => check_derived(&probe, blame, &mut problems),
            None => check_dimensionless(&probe, "/dimensionless", &mut problems),
        }
    }
    let xi = problems
        .optional("/xi", request.xi, |x| (0.0..=1.0).contains(&x), "0 ≤ xi ≤ 1")
        .map(|x| x.unwrap_or(0.5));
    let max_displacement = problems
        .optional(
            "/max_displacement",
            request.max_displacement,
            |y| y > 0.0 && y <= domain::Y_DOT0_MAX,
            "0 < max_displacement ≤ 1e4",
        )
        .map(|y| y.unwrap_or(5.0));
    let point_limit = limits.max_history_points.clamp(2, 10_000) as u64;
    let points = match request.points {
        None => Some(51),
        Some(n) if (2..=point_limit).contains(&n) => Some(n as usize),
        Some(n) => {
            problems.push("/points", json!(n), format!("2 ≤ points ≤ {point_limit}"), "out of range");
            None
        }
    };
    let series = match request.fourier_terms {
        None => Some(GuideSeries::Fourier(engine::DEFAULT_FOURIER_TERMS)),
        Some(FourierTermsInput::Exact(_)) => Some(GuideSeries::Exact),
        Some(FourierTermsInput::Count(n))
            if n >= 1 && n <= limits.max_fourier_terms.min(domain::FOURIER_TERMS_MAX) as u64 =>
        {
            Some(GuideSeries::Fourier(n as usize))
        }
        Some(FourierTermsInput::Count(n)) => {
            problems.push(
                "/fourier_terms",
                json!(n),
                format!("1 ≤ fourier_terms ≤ {}, or \"exact\"", limits.max_fourier_terms),
                "out of range",
            );
            None
        }
    };
    let factor = problems
        .optional(
            "/continuity_factor",
            request.continuity_factor,
            |f| (1.0..=10.0).contains(&f),
            "1 ≤ continuity_factor ≤ 10",
        )
        .map(|f| f.unwrap_or(1.9));
    let inputs = match (structure, xi, max_displacement, points, series, factor) {
        (Some(s), Some(xi), Some(y), Some(n), Some(series), Some(f)) => Some((s, xi, y, n, series, f)),
        _ => None,
    };
    let ((r, k_bar, p, si, _), xi, max_displacement, points, series, factor) =
        problems.into_result(inputs)?;
    let mut models = Vec::new();
    if k_bar.is_some() {
        models.push(("secondary_stiffening", 1.0, force::beta_from_k_bar(k_bar)));
    }
    models.push(("linear", 1.0, 0.0));
    models.push(("linear_continuity", factor, 0.0));
    let curves = models
        .into_iter()
        .map(|(model, f, beta)| {
            // A guide f times stiffer: in its own units r' = r/f; its forces are f times larger
            // in base units.
            let law = ForceLaw { r: r / f, p, beta, series };
            let points = engine::force_deflection_curve(&law, xi, max_displacement, points);
            let displacement: Vec<f64> = points.iter().map(|c| c.displacement).collect();
            let force: Vec<f64> = points.iter().map(|c| c.force * f).collect();
            ForceDeflectionSeries {
                model: model.to_string(),
                continuity_factor: f,
                axial_tension: points.iter().map(|c| c.tension).collect(),
                stiffness: points.iter().map(|c| c.stiffness * f).collect(),
                displacement_m: si.map(|(length, _)| displacement.iter().map(|y| y * length).collect()),
                force_n: si.map(|(_, scale)| force.iter().map(|t| t * scale).collect()),
                displacement,
                force,
            }
        })
        .collect();
    Ok(ForceDeflectionCurve { xi, p, curves })
}
