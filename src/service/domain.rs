//! The engine's document types and functions the service builds on, gathered in one place so
//! the rest of the service names them through `super::domain`.

pub use super::placeholder::{
    force_deflection, simulate, Case, FieldError, ForceDeflectionCurve, ForceDeflectionRequest,
    InvalidCase, Limits, NormalisedCase, SimulationError, SimulationResult, ENGINE_VERSION,
};
