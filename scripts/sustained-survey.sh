#!/usr/bin/env bash
# The survey of docs/sustained-slamming.md, recomputed: the datum skip (cases/datum-skip.json)
# over 100 spans for p in {0, 0.3, 0.6, 0.9}, clearances {5, 10, 15, 25} mm, hoisting speeds
# {5, 15.24, 25} m/s, straight and with 2 mm RMS misalignment (seed 1), undamped; and the
# datum skip at p = 0 and 0.9 with contact damping ratios {0, 0.01, 0.02, 0.05, 0.1, 0.2}.
# Each run is `shaftslam sustained` on the datum document with those fields changed and no
# history. Prints the tables of the write-up (Markdown). Needs python3; ~10 s on two cores.
#   scripts/sustained-survey.sh
#   SHAFTSLAM_BIN=path/to/shaftslam scripts/sustained-survey.sh   # another binary (no build)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
if [ -z "${SHAFTSLAM_BIN:-}" ]; then
    cargo build --release --quiet
    SHAFTSLAM_BIN="$root/target/release/shaftslam"
fi
python3 - "$SHAFTSLAM_BIN" "$root/cases/datum-skip.json" <<'EOF'
import json, subprocess, sys
from concurrent.futures import ThreadPoolExecutor

binary, datum_path = sys.argv[1], sys.argv[2]
datum = json.load(open(datum_path))

def run(p, clearance_m, speed, misaligned, damping=0.0):
    document = json.loads(json.dumps(datum))
    physical = document["physical"]
    physical["axial_load_ratio"] = p
    physical["clearance_a_m"] = physical["clearance_b_m"] = clearance_m
    physical["hoisting_speed_m_s"] = speed
    if misaligned:
        document["misalignment"] = {"rms_m": 0.002, "seed": 1}
    document["contact_damping_ratio"] = damping
    document["history"] = {"points": 0}
    answer = subprocess.run([binary, "sustained", "-"], input=json.dumps(document), capture_output=True, text=True)
    if answer.returncode != 0:
        sys.exit(f"p={p} c={clearance_m} v={speed} misaligned={misaligned} ζ={damping}: {answer.stdout}{answer.stderr}")
    result = json.loads(answer.stdout)
    regime = result["regime"]
    return {
        "first_energy": regime["kinetic_energy_j"][0],
        "last_half_mean": regime["last_half_mean_j"],
        "max_impact": result["summary"]["max_impact_velocity_m_s"],
        "contacts": result["summary"]["contacts"],
        "bunton": result["summary"]["max_bunton_force_n"],
        "regime": result["regime"]["classification"],
        "penetration": max(result["contacts"]["max_penetration_m"], default=0.0),
        "sharing": result["adjacent_span_overlaps"]["fraction_of_run"],
    }

ps, clearances, speeds = [0.0, 0.3, 0.6, 0.9], [0.005, 0.01, 0.015, 0.025], [5.0, 15.24, 25.0]
grid = [(p, c, v, m) for m in (False, True) for p in ps for c in clearances for v in speeds]
with ThreadPoolExecutor(2) as pool:
    results = dict(zip(grid, pool.map(lambda key: run(*key), grid)))
    damping = [(p, z) for p in (0.0, 0.9) for z in (0.0, 0.01, 0.02, 0.05, 0.1, 0.2)]
    damped = dict(zip(damping, pool.map(lambda key: run(key[0], 0.01, 15.24, False, key[1]), damping)))

print("Energy, by hoisting speed (all 32 runs of each):\n")
for v in speeds:
    runs = [results[k] for k in grid if k[2] == v]
    first = [r["first_energy"] / 1e3 for r in runs]
    ratio = [r["last_half_mean"] / r["first_energy"] for r in runs]
    impact = [r["max_impact"] for r in runs]
    print(f"* v_s = {v:g} m/s: after the first contact {min(first):.2g}–{max(first):.2g} kJ; mean over the last "
          f"half {min(ratio):.2g}–{max(ratio):.3g} times that; largest impact velocity {min(impact):.2g}–{max(impact):.3g} m/s")
print()

def counts(keys):
    regimes = [results[k]["regime"] for k in keys]
    return " | ".join(str(regimes.count(r)) for r in ("growing", "bounded", "decaying"))

print("| | growing | bounded | decaying |\n| --- | ---: | ---: | ---: |")
print(f"| straight guides (48 runs) | {counts([k for k in grid if not k[3]])} |")
print(f"| 2 mm RMS misalignment (48 runs) | {counts([k for k in grid if k[3]])} |")
for p in ps:
    print(f"| p = {p:g} (24 runs) | {counts([k for k in grid if k[0] == p])} |")

print("\nLargest bunton force over the four clearances, straight guides (MN):\n")
print("| p | " + " | ".join(f"v_s = {v:g} m/s" for v in speeds) + " |\n| --- | --- | --- | --- |")
for p in ps:
    cells = []
    for v in speeds:
        forces = [results[(p, c, v, False)]["bunton"] / 1e6 for c in clearances]
        cells.append(f"{min(forces):.2g}–{max(forces):.2g} MN")
    print(f"| {p:g} | " + " | ".join(cells) + " |")

datum_run = results[(0.0, 0.01, 15.24, False)]
print(f"\nDatum skip: {datum_run['contacts']} contacts, largest bunton force {datum_run['bunton'] / 1e3:.0f} kN, {datum_run['regime']}")
ratios = []
for p in ps:
    for v in speeds:
        for c in clearances:
            straight, misaligned = results[(p, c, v, False)]["bunton"], results[(p, c, v, True)]["bunton"]
            ratios.append(max(straight, misaligned) / min(straight, misaligned))
print(f"Straight against misaligned, the same shaft: largest bunton force changes by up to {max(ratios):.1f}×")

span_m = 6.1
print("\nLargest penetration of a run against a tenth of the span (0.61 m):\n")
for v in speeds:
    fractions = [results[k]["penetration"] / span_m for k in grid if k[2] == v]
    beyond = [f for f in fractions if f > 0.1]
    print(f"* v_s = {v:g} m/s: beyond in {len(beyond)} of {len(fractions)} runs"
          + (f" ({min(beyond):.0%}–{max(beyond):.0%} of the span)" if beyond else ""))

sharing = [results[k]["sharing"] for k in grid]
print(f"\nTwo plates on adjacent spans of one guide: {min(sharing):.1%}–{max(sharing):.1%} of the run")

print("\n| ζ | p = 0: largest bunton force | regime | p = 0.9: largest bunton force | regime |\n| --- | ---: | --- | ---: | --- |")
for z in (0.0, 0.01, 0.02, 0.05, 0.1, 0.2):
    a, b = damped[(0.0, z)], damped[(0.9, z)]
    print(f"| {z:g} | {a['bunton'] / 1e3:,.0f} kN ({a['contacts']} contacts) | {a['regime']} | "
          f"{b['bunton'] / 1e3:,.0f} kN ({b['contacts']} contacts) | {b['regime']} |".replace(",", " "))
EOF
