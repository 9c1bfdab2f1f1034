"""Uses the Python client generated from openapi/openapi.json against a running server.

Run by scripts/generated-client.sh (which generates the client and starts the server); the
base URL is the first argument. Exits non-zero on any failure.
"""
import sys

from shaftslam_client import Client
from shaftslam_client.api.simulations import get_simulation, run_simulation
from shaftslam_client.models import (
    DimensionlessCase,
    DimensionlessInput,
    HistoryInput,
    SimulationResult,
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
