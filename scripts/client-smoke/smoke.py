"""Uses the Python client generated from openapi/openapi.json against a running server.

Run by scripts/generated-client.sh (which generates the client and starts the server); the
base URL is the first argument. Exits non-zero on any failure.
"""
import sys

from shaftslam_client import Client
from shaftslam_client.api.simulations import get_simulation, run_simulation
from shaftslam_client.api.sustained import run_sustained_slamming
from shaftslam_client.models import (
    DimensionlessCase,
    DimensionlessInput,
    HistoryInput,
    SimulationResult,
    SustainedPhysicalInput,
    SustainedRequest,
    SustainedResult,
    SustainedSkipInput,
)

client = Client(base_url=sys.argv[1])
# The datum shaft of model.md §9 in dimensionless form, summary only.
case = DimensionlessCase(
    dimensionless=DimensionlessInput(r=61.663, k_bar=4.812, p=0.5, v_bar=0.3187, xi0=0.5, y_dot0=3.41),
    history=HistoryInput(points=0),
)
ran = run_simulation.sync_detailed(client=client, body=case)
assert ran.status_code == 200, ran
result = ran.parsed
assert isinstance(result, SimulationResult), type(result)
assert result.summary.max_skip_force > 0, result.summary
fetched = get_simulation.sync_detailed(client=client, id=result.id)
assert fetched.status_code == 200, fetched
assert isinstance(fetched.parsed, SimulationResult)
assert fetched.parsed.summary.rebound_velocity == result.summary.rebound_velocity
print(f"generated client: simulation {result.id}: max skip force {result.summary.max_skip_force:.6g}, "
      f"rebound velocity {result.summary.rebound_velocity:.6g}; fetched again by id")

# The datum skip of sustained.md §6 (cases/datum-skip.json) over 3 spans, summary only: the
# members the schema requires are the generated models' required arguments.
run = SustainedRequest(
    physical=SustainedPhysicalInput(
        skip=SustainedSkipInput(mass_kg=20000, inertia_kg_m2=2.5e5, top_plate_above_cg_m=6.0,
                                bottom_plate_below_cg_m=6.0),
        span_m=6.1, youngs_modulus_pa=2.0e11, area_m2=7.213e-3, midspan_stiffness_n_per_m=427000,
        bunton_stiffness_n_per_m=2.633e7, axial_spring_stiffness_n_per_m=4.9145e7,
        axial_load_ratio=0.0, hoisting_speed_m_s=15.24, impact_velocity_m_s=1.0,
        impact_position=0.5, clearance_a_m=0.01, clearance_b_m=0.01,
    ),
    spans=3,
    history=HistoryInput(points=0),
)
sustained = run_sustained_slamming.sync_detailed(client=client, body=run)
assert sustained.status_code == 200, sustained
assert isinstance(sustained.parsed, SustainedResult), type(sustained.parsed)
assert sustained.parsed.summary.contacts >= 2, sustained.parsed.summary
print(f"generated client: sustained run {sustained.parsed.id}: {sustained.parsed.summary.contacts} contacts, "
      f"largest bunton force {sustained.parsed.summary.max_bunton_force_n:.6g} N")
