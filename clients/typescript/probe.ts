// A front-end's use of the service through types generated from openapi/openapi.json
// (openapi-typescript) and openapi-fetch, compiled with `tsc --strict` (and stricter: see
// tsconfig.json). scripts/typescript-client.sh type-checks it, then runs it against the
// release server on a loopback port: the types must be right *and* true.
//
// `// @ts-expect-error` lines are checks too: tsc fails if such a line compiles, so a schema
// that let a case without `r` through, or typed a CSV answer as an object, fails the script.

import createClient from "openapi-fetch";
import type { components, paths } from "./generated/schema";

type Case = components["schemas"]["Case"];
type SimulationResult = components["schemas"]["SimulationResult"];

// Plain case literals type-check as they are written in api-contract.md.
export const dimensionless: Case = {
  dimensionless: { r: 61.663, k_bar: 4.812, p: 0.5, v_bar: 0.3187, xi0: 0.5, y_dot0: 3.41 },
};
export const withoutAxialSprings: Case = {
  dimensionless: { r: 61.663, k_bar: null, p: 0.5, v_bar: 0.3187, xi0: 0.5, y_dot0: 3.41 },
  history: { points: 50 },
};
export const adaptive: Case = {
  dimensionless: { r: 61.663, p: 0.5, v_bar: 0.3187, xi0: 0.25, y_dot0: 3.41 },
  solver: { method: "adaptive", tolerance: 1e-8, fourier_terms: "exact" },
  guide_model: "secondary_stiffening",
};
export const newmark: Case = {
  dimensionless: { r: 61.663, p: 0.5, v_bar: 0.3187, xi0: 0.25, y_dot0: 3.41 },
  solver: { method: "newmark", time_step: 0.01, fourier_terms: 3 },
  history: { points: 0 },
};
export const physical: Case = {
  physical: {
    effective_mass_kg: 6950,
    span_m: 6.1,
    youngs_modulus_pa: 2.0e11,
    area_m2: 7.213e-3,
    second_moment_m4: 1.0096e-5,
    bunton_stiffness_n_per_m: 2.633e7,
    axial_spring_stiffness_n_per_m: 4.9145e7,
    axial_load_ratio: 0.5,
    hoisting_speed_m_s: 15.24,
    impact_velocity_m_s: 1.0,
    impact_position: 0.5,
  },
  history: { points: 100 },
};

// The adaptive method has no time step (the server answers 422 to one).
export const adaptiveWithStep: Case = {
  dimensionless: { r: 61.663, p: 0.5, v_bar: 0.3187, xi0: 0.25, y_dot0: 3.41 },
  // @ts-expect-error: `time_step` belongs to method `newmark`
  solver: { method: "adaptive", time_step: 0.01 },
};

// A dimensionless case must give r (the server answers 422 without it).
// @ts-expect-error: `r` is missing
export const missingR: Case = { dimensionless: { p: 0.5, v_bar: 0.3187, xi0: 0.5, y_dot0: 3.41 } };

// A sustained run: the datum skip of sustained.md §6 (cases/datum-skip.json), 3 spans.
type SustainedRequest = components["schemas"]["SustainedRequest"];
type SustainedPhysicalInput = components["schemas"]["SustainedPhysicalInput"];
const datumSkip: SustainedPhysicalInput = {
  skip: { mass_kg: 20000, inertia_kg_m2: 2.5e5, top_plate_above_cg_m: 6.0, bottom_plate_below_cg_m: 6.0 },
  span_m: 6.1,
  youngs_modulus_pa: 2.0e11,
  area_m2: 7.213e-3,
  midspan_stiffness_n_per_m: 427000,
  bunton_stiffness_n_per_m: 2.633e7,
  axial_spring_stiffness_n_per_m: 4.9145e7,
  axial_load_ratio: 0.0,
  hoisting_speed_m_s: 15.24,
  impact_velocity_m_s: 1.0,
  impact_position: 0.5,
  clearance_a_m: 0.01,
  clearance_b_m: 0.01,
};
export const sustained: SustainedRequest = { physical: datumSkip, model: "rigid_skip", spans: 3, history: { points: 0 } };

// A run must describe its shaft, and the shaft its clearances (the server answers 422).
// @ts-expect-error: `physical` is missing
export const noShaft: SustainedRequest = { spans: 3 };
// @ts-expect-error: `clearance_b_m` is missing
export const oneClearance: SustainedPhysicalInput = { ...datumSkip, clearance_b_m: undefined };
// A Monte Carlo study needs its run, its seeds and the misalignment's RMS.
// @ts-expect-error: `rms_m` is missing
export const noRms: components["schemas"]["MonteCarloRequest"] = { run: sustained, seeds: 10 };

function check(condition: boolean, what: string): void {
  if (!condition) throw new Error(`probe: ${what}`);
}

export async function probe(baseUrl: string): Promise<void> {
  const client = createClient<paths>({ baseUrl });

  // A case, answered with the result document (typed as such: no `string |`).
  const posted = await client.POST("/v1/simulations", { body: physical });
  if (posted.error) throw new Error(`POST /v1/simulations: ${posted.error.title}`);
  const result: SimulationResult = posted.data;
  const rebound: number = posted.data.summary.rebound_velocity;
  check(rebound > 0, "the rebound velocity is positive");
  check(result.summary_si?.max_bunton_force_n !== undefined, "a physical case has an SI summary");
  check(result.inputs !== undefined && result.inputs !== null, "the result echoes its inputs");

  for (const body of [dimensionless, withoutAxialSprings, adaptive, newmark]) {
    const { data, error } = await client.POST("/v1/simulations", { body });
    if (error) throw new Error(`POST /v1/simulations: ${error.title}: ${error.detail}`);
    check(data.summary.max_skip_force > 0, "every literal computes");
  }

  // Fetched again by id, the same document.
  const again = await client.GET("/v1/simulations/{id}", { params: { path: { id: result.id } } });
  if (again.error) throw new Error(`GET /v1/simulations/{id}: ${again.error.title}`);
  check(again.data.summary.rebound_velocity === rebound, "GET by id gives the same result");

  // CSV: an operation of its own, typed string.
  const csv = await client.GET("/v1/simulations/{id}/csv", {
    params: { path: { id: result.id } },
    parseAs: "text",
  });
  if (csv.error) throw new Error(`GET /v1/simulations/{id}/csv: ${csv.error.title}`);
  const text: string = csv.data;
  check(text.split("\n").some((line) => line.startsWith("tau,")), "the CSV has its header row");
  // @ts-expect-error: a CSV answer is a string, not a result document
  check(csv.data.summary === undefined, "CSV is text");

  // The report: HTML, a string.
  const report = await client.GET("/v1/simulations/{id}/report", {
    params: { path: { id: result.id } },
    parseAs: "text",
  });
  if (report.error) throw new Error(`GET …/report: ${report.error.title}`);
  check(report.data.includes(result.id), "the report names the result");

  // An unknown id: the 404 problem, typed.
  const unknown = await client.GET("/v1/simulations/{id}", { params: { path: { id: "0".repeat(64) } } });
  check(unknown.error?.status === 404, "an unknown id is a 404 problem");

  // A study, answered at once: the sweep document.
  const sweep = await client.POST("/v1/studies/impact-sweep", {
    body: {
      base: { dimensionless: { r: 61.663, k_bar: 4.812, v_bar: 0.3187, y_dot0: 3.41 } },
      p_values: [0, 0.5],
      xi0: { start: 0, stop: 0.9, step: 0.1 },
    },
  });
  if (sweep.error) throw new Error(`POST /v1/studies/impact-sweep: ${sweep.error.title}`);
  // A study route answers 200 with the result or 202 with a job's status (a large study, or
  // `async`): the type says so, and the answer is narrowed by its shape.
  if (!("summary" in sweep.data)) throw new Error("a small sweep is answered at once");
  const velocities: number[] = sweep.data.summary.rebound_velocity;
  check(velocities.length === 20, "a 2 × 10 sweep has 20 rows");
  const studyCsv = await client.GET("/v1/studies/{id}/csv", {
    params: { path: { id: sweep.data.id } },
    parseAs: "text",
  });
  check(typeof studyCsv.data === "string", "the study's CSV is text");

  // A sustained run, answered at once: its contact table's summary.
  const ran = await client.POST("/v1/sustained-slamming", { body: sustained });
  if (ran.error) throw new Error(`POST /v1/sustained-slamming: ${ran.error.title}`);
  // 200 with the run or 202 with a job's status, told apart by shape (CSV is its own operation).
  if (!("contacts" in ran.data)) throw new Error("a 3-span run is answered at once");
  const contacts: number = ran.data.summary.contacts;
  check(contacts >= 2, "the datum skip slams more than once in 3 spans");

  // A study as a job: 202 with its status, polled until it has finished, then its result.
  const submitted = await client.POST("/v1/studies/worst-case", {
    body: {
      base: { dimensionless: { r: 61.663, k_bar: 4.812, v_bar: 0.3187, y_dot0: 3.41 } },
      p_values: [0, 0.3],
      targets: ["bunton_force"],
      async: true,
    },
  });
  check(submitted.response.status === 202, "async: true gives a job");
  if (submitted.error) throw new Error(`POST /v1/studies/worst-case: ${submitted.error.title}`);
  const job = submitted.data;
  if (!("progress" in job)) throw new Error("a 202 answers the job's status");
  const jobId = job.id;
  let state: components["schemas"]["JobState"] = "queued";
  for (let i = 0; i < 600 && (state === "queued" || state === "running"); i++) {
    const polled = await client.GET("/v1/jobs/{id}", { params: { path: { id: jobId } } });
    if (polled.error) throw new Error(`GET /v1/jobs/{id}: ${polled.error.title}`);
    state = polled.data.state;
    if (state === "queued" || state === "running") await new Promise((r) => setTimeout(r, 50));
  }
  check(state === "succeeded", `the job succeeded (${state})`);
  const jobResult = await client.GET("/v1/jobs/{id}/result", { params: { path: { id: jobId } } });
  if (jobResult.error) throw new Error(`GET /v1/jobs/{id}/result: ${jobResult.error.title}`);
  check(jobResult.data.id === job.study_id, "the job's result is its study's");
  const jobCsv = await client.GET("/v1/jobs/{id}/result/csv", { params: { path: { id: jobId } }, parseAs: "text" });
  check(typeof jobCsv.data === "string", "the job's CSV is text");
  const jobReport = await client.GET("/v1/jobs/{id}/report", { params: { path: { id: jobId } }, parseAs: "text" });
  check(jobReport.data?.includes("<svg") === true, "the job's report has plots");
}

// Run as `node build/probe.js http://127.0.0.1:PORT` (Node's own `process`; no @types/node).
declare const process: { argv: string[]; exitCode?: number };
const baseUrl = typeof process === "undefined" ? undefined : process.argv[2];
if (baseUrl) {
  probe(baseUrl).then(
    () => console.log("typescript client probe: ok"),
    (e: unknown) => {
      console.error(e);
      process.exitCode = 1;
    },
  );
}
