//! The engine's document types and functions the service builds on, gathered in one place so
//! the rest of the service names them through `super::domain`.

pub use crate::case::{Case, FieldError, InvalidCase, Limits, NormalisedCase, ENGINE_VERSION};
pub use crate::force_deflection::{force_deflection, ForceDeflectionCurve, ForceDeflectionRequest};
pub use crate::result::{simulate, SimulationError, SimulationResult};
