//! THROWAWAY stand-in for the engine's document layer (`crate::case`, `crate::result`,
//! `crate::simulate`, ...) so the service compiles before the engine lands on main.
//! Removed when main is merged: `domain.rs` then re-exports the real types.
#![allow(missing_docs)]

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

pub const ENGINE_VERSION: &str = "placeholder-0";

#[derive(Deserialize, Serialize, ToSchema, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct Dimensionless {
    pub r: f64,
    pub k_bar: Option<f64>,
    pub p: f64,
    pub v_bar: f64,
    pub xi0: f64,
    pub y_dot0: f64,
}

#[derive(Deserialize, Serialize, ToSchema, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct HistoryRequest {
    pub points: usize,
}

#[derive(Deserialize, Serialize, ToSchema, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct Case {
    pub dimensionless: Option<Dimensionless>,
    #[schema(value_type = Option<Object>)]
    pub physical: Option<serde_json::Value>,
    pub history: Option<HistoryRequest>,
}

#[derive(Clone, Debug)]
pub struct Limits {
    pub max_history_points: usize,
    pub max_spans: f64,
    pub max_fourier_terms: usize,
    pub max_steps: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_history_points: 10_000,
            max_spans: 10.0,
            max_fourier_terms: 50,
            max_steps: 1_000_000,
        }
    }
}

#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct FieldError {
    pub pointer: String,
    pub value: serde_json::Value,
    pub allowed: String,
    pub message: String,
}

#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct InvalidCase {
    pub errors: Vec<FieldError>,
}

#[derive(Serialize, Clone, Debug)]
pub struct NormalisedCase {
    pub parameters: Dimensionless,
    pub points: usize,
}

impl Case {
    pub fn normalise(&self, limits: &Limits) -> Result<NormalisedCase, InvalidCase> {
        let mut errors = Vec::new();
        let Some(d) = &self.dimensionless else {
            return Err(InvalidCase {
                errors: vec![FieldError {
                    pointer: "".into(),
                    value: serde_json::Value::Null,
                    allowed: "exactly one of dimensionless, physical".into(),
                    message: "placeholder supports dimensionless only".into(),
                }],
            });
        };
        if d.r.is_nan() || d.r <= 0.0 {
            errors.push(FieldError {
                pointer: "/dimensionless/r".into(),
                value: d.r.into(),
                allowed: "> 0".into(),
                message: "r must be positive".into(),
            });
        }
        if !(0.0..1.0).contains(&d.xi0) {
            errors.push(FieldError {
                pointer: "/dimensionless/xi0".into(),
                value: d.xi0.into(),
                allowed: "[0, 1)".into(),
                message: "xi0 must be in [0, 1)".into(),
            });
        }
        let points = self.history.as_ref().map_or(200, |h| h.points);
        if points > limits.max_history_points {
            errors.push(FieldError {
                pointer: "/history/points".into(),
                value: points.into(),
                allowed: format!("<= {}", limits.max_history_points),
                message: "too many history points".into(),
            });
        }
        if errors.is_empty() {
            Ok(NormalisedCase {
                parameters: d.clone(),
                points,
            })
        } else {
            Err(InvalidCase { errors })
        }
    }
}

impl NormalisedCase {
    pub fn id(&self) -> String {
        let mut h = blake3::Hasher::new();
        h.update(ENGINE_VERSION.as_bytes());
        h.update(&serde_json::to_vec(self).unwrap());
        h.finalize().to_hex().to_string()
    }
}

#[derive(Serialize, Deserialize, ToSchema, Clone, Debug)]
pub struct Summary {
    pub rebound_position: f64,
    pub contact_time: f64,
    pub rebound_velocity: f64,
    pub max_displacement: f64,
    pub max_skip_force: f64,
    pub max_bunton_force: f64,
    pub max_bending_moment: f64,
}

#[derive(Serialize, Deserialize, ToSchema, Clone, Debug)]
pub struct History {
    pub tau: Vec<f64>,
    pub xi: Vec<f64>,
    pub displacement: Vec<f64>,
    pub skip_force: Vec<f64>,
}

#[derive(Serialize, Deserialize, ToSchema, Clone, Debug)]
pub struct SimulationResult {
    pub id: String,
    pub engine_version: String,
    pub parameters: Dimensionless,
    pub summary: Summary,
    #[schema(value_type = Option<Object>)]
    pub summary_si: Option<serde_json::Value>,
    pub history: Option<History>,
    #[schema(value_type = Option<Object>)]
    pub history_si: Option<serde_json::Value>,
    pub warnings: Vec<String>,
}

#[derive(Debug, Clone)]
pub enum SimulationError {
    EventDidNotEnd { tau: f64 },
}

impl std::fmt::Display for SimulationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SimulationError::EventDidNotEnd { tau } => {
                write!(f, "the contact did not end by tau = {tau}")
            }
        }
    }
}

impl std::error::Error for SimulationError {}

pub fn simulate(case: &NormalisedCase) -> Result<SimulationResult, SimulationError> {
    let d = &case.parameters;
    if d.y_dot0 < 0.0 {
        return Err(SimulationError::EventDidNotEnd { tau: 100.0 });
    }
    let n = case.points;
    let tau: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
    let xi: Vec<f64> = tau.iter().map(|t| d.xi0 + d.v_bar * t).collect();
    let displacement: Vec<f64> = tau.iter().map(|t| d.y_dot0 * t.sin()).collect();
    let skip_force: Vec<f64> = displacement.iter().map(|y| y * d.r).collect();
    Ok(SimulationResult {
        id: case.id(),
        engine_version: ENGINE_VERSION.into(),
        parameters: d.clone(),
        summary: Summary {
            rebound_position: d.xi0 + 1.0,
            contact_time: 3.0,
            rebound_velocity: d.y_dot0 * 1.5,
            max_displacement: d.y_dot0,
            max_skip_force: d.y_dot0 * d.r,
            max_bunton_force: 1.0,
            max_bending_moment: 2.0,
        },
        summary_si: None,
        history: (n > 0).then_some(History {
            tau,
            xi,
            displacement,
            skip_force,
        }),
        history_si: None,
        warnings: vec![],
    })
}

#[derive(Deserialize, Serialize, ToSchema, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct ForceDeflectionRequest {
    pub k_bar: Option<f64>,
    pub p: f64,
    pub points: Option<usize>,
}

#[derive(Serialize, ToSchema, Clone, Debug)]
pub struct ForceDeflectionCurve {
    pub displacement: Vec<f64>,
    pub force: Vec<f64>,
}

pub fn force_deflection(req: &ForceDeflectionRequest) -> Result<ForceDeflectionCurve, InvalidCase> {
    if req.p >= 1.0 {
        return Err(InvalidCase {
            errors: vec![FieldError {
                pointer: "/p".into(),
                value: req.p.into(),
                allowed: "< 1".into(),
                message: "p must be below the Euler load".into(),
            }],
        });
    }
    let n = req.points.unwrap_or(50);
    let displacement: Vec<f64> = (0..n).map(|i| i as f64 * 0.1).collect();
    let force = displacement.iter().map(|y| y * (1.0 - req.p)).collect();
    Ok(ForceDeflectionCurve {
        displacement,
        force,
    })
}
