//! What the service computes with: the engine behind a small trait, so tests can wrap it
//! (to make a simulation slow, or panic) without touching the routes.

use super::domain::{
    self, ForceDeflectionCurve, ForceDeflectionRequest, InvalidCase, Limits, NormalisedCase, SimulationError,
    SimulationResult,
};

/// The computations behind the API. Called on the blocking pool, never on async workers.
pub trait Engine: Send + Sync + 'static {
    /// One slamming event.
    fn simulate(&self, case: &NormalisedCase) -> Result<SimulationResult, SimulationError>;
    /// The static force–deflection curves of the guide.
    fn force_deflection(
        &self,
        req: &ForceDeflectionRequest,
        limits: &Limits,
    ) -> Result<ForceDeflectionCurve, InvalidCase>;
}

/// The real engine of this crate.
#[derive(Debug, Clone, Copy, Default)]
pub struct ShaftslamEngine;

impl Engine for ShaftslamEngine {
    fn simulate(&self, case: &NormalisedCase) -> Result<SimulationResult, SimulationError> {
        domain::simulate(case)
    }

    fn force_deflection(
        &self,
        req: &ForceDeflectionRequest,
        limits: &Limits,
    ) -> Result<ForceDeflectionCurve, InvalidCase> {
        domain::force_deflection(req, limits)
    }
}
