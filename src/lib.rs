//! shaftslam: slamming of mine-shaft skips on guides with secondary stiffening.
//!
//! * [`engine`] — the physics core (pure computation, model.md).
//! * [`sustained`] — sustained slamming: many contacts up the shaft on two guides (sustained.md).
//!
//! See ARCHITECTURE.md for the map of the code.

pub mod case;
pub mod cli;
pub mod engine;
pub mod force_deflection;
pub mod numbers;
pub mod report;
pub mod result;
pub mod service;
pub mod studies;
pub mod sustained;

pub use case::{Case, InvalidCase, Limits, NormalisedCase, ENGINE_VERSION};
pub use force_deflection::{force_deflection, ForceDeflectionCurve, ForceDeflectionRequest};
pub use result::{simulate, SimulationError, SimulationResult};
