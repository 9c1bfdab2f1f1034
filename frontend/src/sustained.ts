// Sustained slamming (sustained.md, POST /v1/sustained-slamming): the run's form, and its
// result — summary and regime, the plates' paths across the free play against height with the
// contacts marked, the envelopes per bunton level and per span, the return map, the energy
// after each contact, the contact table. Long runs come back as jobs, followed by the page's
// one progress bar (main.ts).

import type { components } from "./api";
import { buildFields, clearErrors, CONTROLS, fieldText, getAt, nonNumbers, readControls, showErrors, type Control, type FieldDef } from "./form";
import { clearPlots, format, plots as drawPlots, type PlotSpec, type Series } from "./plot";

type Schemas = components["schemas"];
export type SustainedResult = Schemas["SustainedResult"];

/** What the sustained page needs of the rest of the page (main.ts). */
export interface SustainedContext {
  /** POSTs `body` to /v1/sustained-slamming: the answer's status, document and cache header. */
  post(body: Record<string, unknown>): Promise<{ status: number; data: unknown; cache: string }>;
  /** Follows job `id` of a sustained run with the page's progress bar until it ends. */
  /** Follows job `id` (its request `body`, so that a link to the job can carry it). */
  followJob(id: string, first: unknown, body: Record<string, unknown>): Promise<void>;
  /** Shows a problem answer at the fields of the sustained form. */
  reportProblem(problem: unknown, status: number): void;
  /** POSTs `body` to /v1/studies/sustained-monte-carlo: the answer's status and document. */
  postMonteCarlo(body: Record<string, unknown>): Promise<{ status: number; data: unknown; cache: string }>;
  /** Follows job `id` of a Monte Carlo study (its request `body`) until it ends. */
  followMonteCarlo(id: string, first: unknown, body: Record<string, unknown>): Promise<void>;
  /** Shows a Monte Carlo study's problem at the fields of both forms (the run's under `/run`). */
  reportMonteCarloProblem(problem: unknown, status: number): void;
  /** CSV of `path` (GET, or `init` for a POST). */
  fetchCsv(path: string, init?: RequestInit): Promise<string>;
  /** The contact table as CSV: of the job `jobId`, or of `body` posted again. */
  csv(body: Record<string, unknown>, jobId?: string): Promise<string>;
  save(name: string, type: string, text: string): void;
  /** A link that runs `body` again (from the cache while the service keeps it). */
  link(body: Record<string, unknown>): string;
  /** The same for a Monte Carlo study `body`. */
  monteCarloLink(body: Record<string, unknown>): string;
  /** The printable report of a finished job, or (`jobId` undefined) of result `id` in the cache. */
  reportHref(jobId: string | undefined, id: string): string;
  table(caption: string, head: string[], rows: (string | number)[][]): HTMLElement;
}

/** Palette indices (plot.ts) of the guides, the same in every plot; the plates are 0 and 1. */
const GUIDE_A = 2;
const GUIDE_B = 4;

const $ = <T extends HTMLElement = HTMLElement>(id: string): T => document.getElementById(id) as T;

// ---------------------------------------------------------------- the form

const SKIP: FieldDef[] = [
  { pointer: "/physical/skip/mass_kg", label: "Skip mass m", unit: "kg" },
  { pointer: "/physical/skip/inertia_kg_m2", label: "Moment of inertia I_G", unit: "kg·m²", help: "about the centre of gravity" },
  { pointer: "/physical/skip/top_plate_above_cg_m", label: "Top plate above the CG l₁", unit: "m" },
  { pointer: "/physical/skip/bottom_plate_below_cg_m", label: "Bottom plate below the CG l₂", unit: "m", help: "rigid skip only" },
];

const PHYSICAL: FieldDef[] = [
  { pointer: "/physical/span_m", label: "Span l (bunton spacing)", unit: "m" },
  { pointer: "/physical/youngs_modulus_pa", label: "Young's modulus E", unit: "Pa" },
  { pointer: "/physical/area_m2", label: "Guide section area A", unit: "m²" },
  { pointer: "/physical/midspan_stiffness_n_per_m", label: "Guide midspan stiffness k_g", unit: "N/m", help: "or the second moment below" },
  { pointer: "/physical/second_moment_m4", label: "Second moment I", unit: "m⁴", help: "instead of k_g" },
  { pointer: "/physical/continuity_factor", label: "Continuity factor", unit: "–", help: "multiplies k_g (default 1)" },
  { pointer: "/physical/bunton_stiffness_n_per_m", label: "Bunton stiffness k_b", unit: "N/m" },
  { pointer: "/physical/axial_spring_stiffness_n_per_m", label: "Axial spring stiffness k_a", unit: "N/m", help: "0 or blank: no axial springs" },
  { pointer: "/physical/axial_load_ratio", label: "Axial load ratio p", unit: "–", help: "−100 ≤ p < 1; or the axial force below" },
  { pointer: "/physical/axial_force_n", label: "Axial force", unit: "N", help: "instead of p" },
  { pointer: "/physical/hoisting_speed_m_s", label: "Hoisting speed v_s", unit: "m/s" },
  { pointer: "/physical/impact_velocity_m_s", label: "Impact velocity u₀", unit: "m/s", help: "of the top plate into guide A" },
  { pointer: "/physical/impact_position", label: "First impact position ξ0", unit: "spans", help: "from the bunton below, 0 ≤ ξ0 < 1" },
  { pointer: "/physical/clearance_a_m", label: "Clearance to guide A c_A", unit: "m", help: "free play of each plate face, skip centred" },
  { pointer: "/physical/clearance_b_m", label: "Clearance to guide B c_B", unit: "m" },
];

const RUN: FieldDef[] = [
  { pointer: "/model", label: "Model", kind: "select", options: ["rigid_skip", "corner"], help: "rigid skip: both plates; corner: the top plate with the effective mass" },
  { pointer: "/spans", label: "Hoisting distance", unit: "spans", help: "from the first impact" },
  { pointer: "/initial/bottom_plate_offset_m", label: "Bottom plate's initial offset", unit: "m", help: "towards A positive; blank: centred (rigid skip)" },
  { pointer: "/initial/bottom_plate_velocity_m_s", label: "Bottom plate's initial velocity", unit: "m/s", help: "towards A positive; blank: at rest" },
  { pointer: "/contact_damping_ratio", label: "Contact damping ratio ζ", unit: "–", help: "0 or blank: the thesis' undamped model" },
  { pointer: "/async", label: "Run as a job (progress, cancel)", kind: "checkbox" },
  { pointer: "/convergence_check", label: "Check convergence (the run again at a tenth of the tolerance, compared contact by contact; ~2.2× the work)", kind: "checkbox" },
];

const GENERATED: FieldDef[] = [
  { pointer: "/misalignment/rms_m", label: "RMS offset per level", unit: "m" },
  { pointer: "/misalignment/seed", label: "Seed", unit: "–", help: "the same seed gives the same shaft" },
];

/** The Monte Carlo study's own members; the run is the form above's (`/run`). */
const MONTE_CARLO: FieldDef[] = [
  { pointer: "/seeds", label: "Seeds", unit: "runs", help: "the seeds 0 … count − 1, one shaft each" },
  { pointer: "/rms_m", label: "RMS offset per level", unit: "m", help: "of every seed's generated misalignment" },
  { pointer: "/histogram_bins", label: "Histogram bins", unit: "bins", help: "default 20" },
];

/** The study the Monte Carlo form opens with: 100 shafts at 2 mm RMS (~1 s of work for the datum skip). */
const MONTE_CARLO_START: Record<string, unknown> = { seeds: 100, rms_m: 0.002 };

/** What a misalignment table's empty field shows: the form of its text. */
const OFFSETS_PLACEHOLDER = "0, 0.0012, -0.0008, 0.0005, …\n(or one per line)";

const TABLE: FieldDef[] = [
  {
    pointer: "/misalignment/a_m", label: "Guide A offsets", unit: "m", kind: "list", multiline: true, placeholder: OFFSETS_PLACEHOLDER,
    help: "one per bunton level, towards A positive, from below the bottom plate's start to above the top plate's end; separated by commas, spaces or new lines (a wrong count is answered with the count needed)",
  },
  { pointer: "/misalignment/b_m", label: "Guide B offsets", unit: "m", kind: "list", multiline: true, placeholder: OFFSETS_PLACEHOLDER },
];

const OPTIONS: FieldDef[] = [
  { pointer: "/guide_model", label: "Guide model", kind: "select", options: ["", "secondary_stiffening", "linear"] },
  { pointer: "/solver/fourier_terms", label: "Fourier terms N", kind: "terms", help: "1–1000 or “exact”" },
  { pointer: "/solver/tolerance", label: "Tolerance", unit: "–", help: "default 1e-8" },
  { pointer: "/solver/max_spans", label: "Max spans one contact lasts", unit: "spans", help: "default 10" },
  { pointer: "/history/points", label: "History points", unit: "points", help: "default 1000; 0: no paths" },
];

/** The datum skip of sustained.md §6 (the datum shaft of model.md §9 with two guides). */
export const DATUM_SKIP: Record<string, unknown> = {
  physical: {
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
  },
  model: "rigid_skip",
  spans: 100,
};

/** Presets: a short `label` for the drop-down at the form's width, the whole `title` as its tooltip. */
const PRESETS: { id: string; label: string; title: string; body: Record<string, unknown> }[] = [
  { id: "datum-skip", label: "Datum skip", title: "Datum skip (sustained.md §6: rigid skip, p = 0, 100 spans)", body: DATUM_SKIP },
  {
    id: "datum-skip-misaligned",
    label: "Datum skip, p = 0.3, misaligned",
    title: "Datum skip, p = 0.3, 2 mm RMS misalignment (seed 7)",
    body: { ...DATUM_SKIP, physical: { ...(DATUM_SKIP.physical as object), axial_load_ratio: 0.3 }, misalignment: { rms_m: 0.002, seed: 7 } },
  },
  {
    id: "datum-corner",
    label: "Datum skip, corner model",
    title: "Datum skip, corner model (effective mass, one plate)",
    body: { ...DATUM_SKIP, model: "corner" },
  },
];

function misalignmentMode(): "none" | "generated" | "table" {
  const v = document.querySelector<HTMLInputElement>('input[name="misalignment"]:checked')?.value;
  return v === "generated" || v === "table" ? v : "none";
}

function setMisalignmentMode(m: "none" | "generated" | "table"): void {
  for (const r of document.querySelectorAll<HTMLInputElement>('input[name="misalignment"]')) r.checked = r.value === m;
  $("misalignment-generated").hidden = m !== "generated";
  $("misalignment-table").hidden = m !== "table";
}

/** The request the form describes (text where a number does not parse: the server judges). */
export function readSustained(): Record<string, unknown> {
  const body: Record<string, unknown> = {};
  for (const id of ["sustained-skip", "sustained-physical", "sustained-run", "sustained-option-fields"]) readControls($(id), body);
  const m = misalignmentMode();
  if (m !== "none") readControls($(m === "generated" ? "misalignment-generated" : "misalignment-table"), body);
  return body;
}

/** Fills the form with `body` (every other field blank). */
export function writeSustained(body: Record<string, unknown>): void {
  for (const el of document.querySelectorAll<Control>(`#sustained-form ${CONTROLS}`)) {
    const v = getAt(body, el.dataset.pointer!);
    if (el instanceof HTMLInputElement && el.type === "checkbox") el.checked = v === true;
    else if (Array.isArray(v)) el.value = v.map(fieldText).join(", ");
    else el.value = v === undefined || v === null ? (el instanceof HTMLSelectElement ? el.options[0]?.value ?? "" : "") : fieldText(v);
  }
  const mis = body.misalignment as Record<string, unknown> | undefined;
  setMisalignmentMode(!mis ? "none" : mis.a_m !== undefined || mis.b_m !== undefined ? "table" : "generated");
  ($("sustained-options") as HTMLDetailsElement).open = body.solver !== undefined || body.guide_model !== undefined || body.history !== undefined;
}

/**
 * The Monte Carlo study the forms describe: the run form's request as `run` (without its own
 * misalignment, which each seed supplies, without `async` (a run inside a study is no job of
 * its own) and without its convergence check), the study's members, and `async` (a study of
 * many runs is always a job here).
 */
export function readMonteCarlo(): Record<string, unknown> {
  const run = readSustained();
  delete run.misalignment;
  delete run.async;
  // (A study's runs are not checked one by one: the service refuses it in a study's run.)
  delete run.convergence_check;
  return { run, ...readControls($("monte-carlo-fields")), async: true };
}

/** Fills both forms with the Monte Carlo study `body` (its run in the run form). */
export function writeMonteCarlo(body: Record<string, unknown>): void {
  if (body.run && typeof body.run === "object") writeSustained(body.run as Record<string, unknown>);
  for (const el of $("monte-carlo-fields").querySelectorAll<Control>(CONTROLS)) {
    const v = getAt(body, el.dataset.pointer!);
    el.value = v === undefined || v === null ? "" : Array.isArray(v) ? v.map(fieldText).join(", ") : fieldText(v);
  }
}

// ---------------------------------------------------------------- the result

const current: { result?: SustainedResult; body?: Record<string, unknown>; jobId?: string } = {};
let ctx: SustainedContext;

/** The sustained form's own pointers: the request's. */
export function runSustainedBody(body: Record<string, unknown>): Promise<void> {
  return run(body);
}

async function run(body: Record<string, unknown>): Promise<void> {
  const status = $("sustained-status");
  clearErrors($("sustained-form"), $("sustained-errors"));
  // (The Monte Carlo form's problems may name the run's fields: a new run clears them too.)
  clearErrors($("sustained-forms"), $("monte-carlo-errors"));
  const notNumbers = nonNumbers($("sustained-form"));
  if (notNumbers.length) {
    status.textContent = "Some fields are not numbers.";
    showErrors($("sustained-form"), $("sustained-errors"), `${notNumbers.length} field${notNumbers.length > 1 ? "s" : ""} to correct`, notNumbers);
    markStale("sustained-result", "The run was not started: some fields are not numbers.");
    return;
  }
  status.textContent = "Running…";
  $("run-sustained").setAttribute("aria-busy", "true");
  const before = current.result;
  try {
    const { status: code, data, cache } = await ctx.post(body);
    if (code === 202) {
      current.body = body;
      await ctx.followJob((data as { id: string }).id, data, body);
    } else if (code === 200) {
      status.textContent = `Done (${cache === "hit" ? "from the cache" : "computed now"}).`;
      showSustained(data as SustainedResult, body, undefined, cache);
    } else {
      ctx.reportProblem(data, code);
      markStale("sustained-result", "The service refused the run of the form's inputs.");
      return;
    }
    // The result is above the form (the results column's top, or below both forms on a
    // phone): bring it into view when it arrives.
    if (current.result !== before) bringIntoView($("sustained-result"));
  } catch (e) {
    status.textContent = `The service did not answer: ${String(e)}`;
    markStale("sustained-result", "The run of the form's inputs failed.");
  } finally {
    $("run-sustained").removeAttribute("aria-busy");
  }
}

/** Runs the Monte Carlo study `body` (from the forms or a link). */
export function runMonteCarloBody(body: Record<string, unknown>): Promise<void> {
  return runMonteCarlo(body);
}

async function runMonteCarlo(body: Record<string, unknown>): Promise<void> {
  const status = $("monte-carlo-status");
  const forms = $("sustained-forms");
  clearErrors(forms, $("monte-carlo-errors"));
  const notNumbers = [...nonNumbers($("sustained-form")), ...nonNumbers($("monte-carlo-form"))];
  if (notNumbers.length) {
    status.textContent = "Some fields are not numbers.";
    showErrors(forms, $("monte-carlo-errors"), `${notNumbers.length} field${notNumbers.length > 1 ? "s" : ""} to correct`, notNumbers);
    markStale("monte-carlo-result", "The study was not started: some fields are not numbers.");
    return;
  }
  // (Its job's progress then says in this line how far it is: main.ts' followJob.)
  status.textContent = "Starting the study…";
  $("run-monte-carlo").setAttribute("aria-busy", "true");
  const before = study.result;
  try {
    const { status: code, data } = await ctx.postMonteCarlo(body);
    if (code === 202 || code === 200) {
      if (code === 202) await ctx.followMonteCarlo((data as { id: string }).id, data, body);
      else {
        // (A study the cache still holds is answered at once, job or not.)
        status.textContent = "Done (from the cache).";
        showMonteCarlo(data as MonteCarloResult, undefined, body);
      }
      // The result is far above the form at a desktop's width (the results column's top),
      // below both forms on a phone: bring it into view when it arrives.
      if (study.result !== before) bringIntoView($("monte-carlo-result"));
      return;
    }
    ctx.reportMonteCarloProblem(data, code);
    markStale("monte-carlo-result", "The service refused the study of the forms' inputs.");
  } catch (e) {
    status.textContent = `The service did not answer: ${String(e)}`;
    markStale("monte-carlo-result", "The study of the forms' inputs failed.");
  } finally {
    $("run-monte-carlo").removeAttribute("aria-busy");
  }
}

/** Scrolls `el` to the viewport's top unless its top is in view already. */
function bringIntoView(el: HTMLElement): void {
  if (el.hidden) return;
  const top = el.getBoundingClientRect().top;
  if (top < 0 || top > window.innerHeight * 0.75) el.scrollIntoView({ block: "start" });
}

/**
 * Marks the result `id` on the page (the run's or the Monte Carlo study's) as belonging to
 * earlier inputs than the form's, `why` (a later run of its form was refused or failed): a
 * note at its top, the rest dimmed, until the next result of that form replaces it.
 */
export function markStale(id: "sustained-result" | "monte-carlo-result", why: string): void {
  const el = $(id);
  if (el.hidden) return;
  let note = el.querySelector<HTMLElement>(":scope > .stale-note");
  if (!note) {
    note = document.createElement("p");
    note.className = "stale-note";
    note.id = `${id}-stale`;
    note.dataset.testid = `${id}-stale`;
    el.prepend(note);
  }
  note.textContent = `${why} Shown below is still the previous ${id === "sustained-result" ? "run" : "study"}, of its own inputs, not the form's: its link, downloads and report are that one's.`;
  note.hidden = false;
  el.classList.add("stale");
}

/** The result `id` is the form's again (a new result of it is shown). */
function clearStale(id: "sustained-result" | "monte-carlo-result"): void {
  const el = $(id);
  el.classList.remove("stale");
  const note = el.querySelector<HTMLElement>(":scope > .stale-note");
  if (note) note.hidden = true;
}

export type MonteCarloResult = Schemas["MonteCarloResult"];
const study: { result?: MonteCarloResult; body?: Record<string, unknown>; jobId?: string } = {};

/**
 * Shows a Monte Carlo study over misalignment seeds (`jobId` when it came from a job: its CSV
 * and report are the job's): the distribution of the largest bunton force of each run and the
 * fraction of runs that grow.
 */
export function showMonteCarlo(s: MonteCarloResult, jobId: string | undefined, body?: Record<string, unknown>): void {
  study.result = s;
  study.body = body ?? study.body;
  study.jobId = jobId;
  // A job's address is its link (set while it was followed); a study answered at once gets
  // one that runs it again, so the address bar never names another study.
  if (!jobId && study.body) history.replaceState(null, "", ctx.monteCarloLink(study.body));
  $("monte-carlo-result").hidden = false;
  clearStale("monte-carlo-result");
  $("sustained-empty").hidden = true;
  $("monte-carlo-id").textContent = s.id;
  $("monte-carlo-engine").textContent = s.engine_version;
  $("engine-version").textContent = s.engine_version;
  $("monte-carlo-runs").textContent =
    `${s.seeds.length} sustained-slamming runs (misalignment seeds), ${s.model === "corner" ? "corner" : "rigid skip"} model, ${format(s.inputs.spans)} spans each`;
  ($("monte-carlo-report") as HTMLAnchorElement).href = ctx.reportHref(jobId, s.id);
  const count = (c: string) => s.classification.filter((x) => x === c).length;
  const kN = (v: number) => `${format(v / 1e3)} kN`;
  const at = (p: number) => {
    const i = s.quantiles.probability.findIndex((q) => Math.abs(q - p) < 1e-12);
    return i < 0 ? "–" : kN(s.quantiles.value_n[i]);
  };
  const rows: [string, string, string][] = [
    ["rms", "Misalignment RMS per level", `${format(s.rms_m * 1e3)} mm`],
    ["growing", "Runs growing", `${count("growing")} of ${s.seeds.length} (fraction ${format(s.fraction_growing)})`],
    ["bounded", "Runs bounded; decaying", `${count("bounded")}; ${count("decaying")}`],
    ["mean", "Largest bunton force of a run: mean", kN(s.mean_max_bunton_force_n)],
    ["median", "… median", at(0.5)],
    ["p95", "… 95 % quantile", at(0.95)],
    ["max", "… largest over all runs", kN(Math.max(...s.max_bunton_force_n))],
  ];
  const tbody = $("monte-carlo-summary").querySelector("tbody")!;
  tbody.replaceChildren();
  for (const [key, label, text] of rows) {
    const tr = document.createElement("tr");
    tr.append(Object.assign(document.createElement("th"), { scope: "row", textContent: label }));
    const td = Object.assign(document.createElement("td"), { textContent: text });
    td.dataset.testid = `mc-${key}`;
    tr.append(td);
    tbody.append(tr);
  }
  const parent = $("monte-carlo-plots");
  clearPlots(parent);
  const h = s.histogram;
  // The histogram as a step curve: each bin's count held across it.
  const x: number[] = [];
  const runs: number[] = [];
  h.counts.forEach((n, i) => {
    x.push(h.edges_n[i] * 1e-3, h.edges_n[i + 1] * 1e-3);
    runs.push(n, n);
  });
  drawPlots(parent, [{ title: "Histogram of the largest bunton force of each run", xLabel: "largest bunton force of a run [kN]", yLabel: "runs", x, series: [{ label: "runs", values: runs }] }]);
  $("monte-carlo-tables").replaceChildren(
    ctx.table(
      `Quantiles of the largest bunton force over ${s.seeds.length} runs at ${format(s.rms_m * 1e3)} mm RMS`,
      ["probability", "largest bunton force [kN]"],
      s.quantiles.probability.map((p, i) => [format(p), s.quantiles.value_n[i] * 1e-3]),
    ),
  );
}

async function downloadMonteCarloCsv(): Promise<void> {
  const s = study.result;
  if (!s) return;
  try {
    const text = study.jobId
      ? await ctx.fetchCsv(`/v1/jobs/${encodeURIComponent(study.jobId)}/result`)
      : await ctx.fetchCsv("/v1/studies/sustained-monte-carlo", { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify({ ...study.body, async: false }) });
    ctx.save(`shaftslam-monte-carlo-${s.id}.csv`, "text/csv", text);
  } catch (e) {
    $("monte-carlo-status").textContent = `The CSV could not be fetched: ${String(e)}`;
  }
}

/** Shows a run: `jobId` when it came from a job (its CSV and report are the job's). */
export function showSustained(r: SustainedResult, body: Record<string, unknown> | undefined, jobId?: string, cache = ""): void {
  current.result = r;
  current.body = body ?? current.body;
  current.jobId = jobId;
  $("sustained-empty").hidden = true;
  $("sustained-result").hidden = false;
  clearStale("sustained-result");
  $("sustained-id").textContent = r.id;
  $("sustained-engine").textContent = r.engine_version;
  $("engine-version").textContent = r.engine_version;
  $("sustained-model").textContent = r.model === "corner" ? "corner (effective mass, top plate)" : "rigid skip (top and bottom plates)";
  $("sustained-cache").textContent = jobId ? `job ${jobId}` : cache === "hit" ? "from the cache" : cache === "miss" ? "computed now" : cache || "–";
  const link = $("sustained-link") as HTMLInputElement;
  // A job opened from a link without its request: the link to the job itself (while it is kept).
  link.value = current.body ? ctx.link(current.body) : location.href;
  if (current.body && !jobId) history.replaceState(null, "", link.value);
  const report = $("sustained-report") as HTMLAnchorElement;
  report.hidden = false;
  report.href = ctx.reportHref(jobId, r.id);
  $("sustained-warnings").replaceChildren(...r.warnings.map((w) => Object.assign(document.createElement("li"), { textContent: w })));
  renderSummary(r);
  renderPlots(r);
  renderContacts(r);
}

function renderSummary(r: SustainedResult): void {
  const s = r.summary;
  const g = r.regime;
  const o = r.adjacent_span_overlaps;
  const kN = (v: number) => `${format(v / 1e3)} kN`;
  const rows: [string, string, string, number?][] = [
    ["contacts", "Contacts", String(s.contacts), s.contacts],
    ["max_bunton_force_n", "Largest bunton force", kN(s.max_bunton_force_n), s.max_bunton_force_n],
    ["max_bunton_force_over_weight", "Largest bunton force over the skip weight m·g", `${format(s.max_bunton_force_over_weight)} × the skip's weight`, s.max_bunton_force_over_weight],
    ["max_skip_force_n", "Largest contact force on the skip", kN(s.max_skip_force_n), s.max_skip_force_n],
    ["max_bending_moment_n_m", "Largest bending moment", `${format(s.max_bending_moment_n_m / 1e3)} kN·m`, s.max_bending_moment_n_m],
    ["max_impact_velocity_m_s", "Largest impact velocity", `${format(s.max_impact_velocity_m_s)} m/s`, s.max_impact_velocity_m_s],
    ["hoisted_distance_m", "Hoisted distance", `${format(s.hoisted_distance_m)} m`, s.hoisted_distance_m],
    ["misalignment", "Guide misalignment", misalignmentText(r.inputs.misalignment)],
    ["classification", "Regime", g.classification],
    ["criterion", "Criterion", g.criterion],
    ...(r.convergence_check ? [["convergence", "Convergence check", r.convergence_check.verdict] as [string, string, string]] : []),
    ["growth_per_span", "Energy growth per span (whole run; last half)", `${format(g.growth_per_span * 100)} %; ${format(g.last_half_growth_per_span * 100)} %`, g.growth_per_span],
    ["last_half_mean_j", "Lateral energy after contacts, last half: mean; max", `${format(g.last_half_mean_j / 1e3)} kJ; ${format(g.last_half_max_j / 1e3)} kJ`, g.last_half_mean_j],
  ];
  const cut = r.contacts.ended.filter((e) => !e).length;
  if (cut) rows.splice(1, 0, ["cut", "Contacts still in progress at the run's end (cut there)", String(cut), cut]);
  // The corner model has one plate: no two plates to share a bunton.
  if (r.model !== "corner") rows.push(["adjacent", "Two plates on adjacent spans of one guide (shared bunton)", `${o.count} times, ${format(o.fraction_of_run * 100)} % of the run`, o.count]);
  const body = $("sustained-summary").querySelector("tbody")!;
  body.replaceChildren();
  for (const [key, label, text, value] of rows) {
    const tr = document.createElement("tr");
    tr.append(Object.assign(document.createElement("th"), { scope: "row", textContent: label }));
    const td = document.createElement("td");
    td.textContent = text;
    td.dataset.testid = `sus-${key}`;
    if (value !== undefined) td.dataset.value = String(value);
    if (key === "criterion" || key === "convergence") td.className = "wrap";
    if (key === "classification") td.className = `regime regime-${text}`;
    tr.append(td);
    body.append(tr);
  }
}

/** The shaft a run was on, in words (the result's own inputs, not the form's). */
function misalignmentText(m: Schemas["Misalignment"]): string {
  switch (m.kind) {
    case "none":
      return "none (straight guides)";
    case "generated":
      return `${format(m.rms_m * 1e3)} mm RMS, seed ${m.seed}`;
    case "table":
      return `a table of ${m.a_m.length} bunton levels from level ${m.first_level}`;
  }
}

/** Linear interpolation of `ys` (at ascending `xs`) at `x`. */
function interpolate(xs: number[], ys: number[], x: number): number {
  if (xs.length === 0) return NaN;
  let lo = 0;
  let hi = xs.length - 1;
  if (x <= xs[0]) return ys[0];
  if (x >= xs[hi]) return ys[hi];
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (xs[mid] <= x) lo = mid;
    else hi = mid;
  }
  const t = (x - xs[lo]) / (xs[hi] - xs[lo] || 1);
  return ys[lo] + t * (ys[hi] - ys[lo]);
}

/**
 * Series on different x grids joined onto the union of their x values (ascending): each
 * series null where it has no value. `grids[i]` is the x of `columns[i]` (ascending).
 */
function join(grids: number[][], columns: (number | null)[][][]): { x: number[]; values: (number | null)[][] } {
  const x = [...new Set(grids.flat())].sort((a, b) => a - b);
  const index = new Map(x.map((v, i) => [v, i]));
  const values: (number | null)[][] = [];
  grids.forEach((grid, g) => {
    for (const col of columns[g]) {
      const out: (number | null)[] = new Array<number | null>(x.length).fill(null);
      grid.forEach((xv, i) => (out[index.get(xv)!] = col[i]));
      values.push(out);
    }
  });
  return { x, values };
}

/** What the paths plot shows: the whole paths, or the free play between the guide faces. */
type PathsView = "whole" | "free-play";

/**
 * Spans of the run the free-play view opens on, as the report's free-play figure shows them:
 * crossings of the free play, each a small fraction of a span, stay apart at a plot's width
 * (over a run of 100 spans they merge into a band).
 */
const FREE_PLAY_SPANS = 5;

function pathsView(): PathsView {
  return document.querySelector<HTMLInputElement>('input[name="sustained-paths-view"]:checked')?.value === "free-play" ? "free-play" : "whole";
}

/** A guide face where a plate meets it, in mm. */
interface Face {
  label: string;
  mm: number[];
  /** Guide A's face (B's: false). */
  ofA: boolean;
  /** Palette index: the plate's colour when each plate meets faces of its own, else grey. */
  colour: number;
}

/**
 * The guide faces, in mm, where the plates meet them (a plate's position plus its gap): ±c
 * for straight guides, the same for both plates. Misaligned guides have their faces offset
 * per bunton level, and the two plates, 12 m or so apart, are at different levels: then each
 * plate's faces, in its colour.
 */
function facesOf(h: NonNullable<SustainedResult["history"]>): { faces: Face[]; byPlate: { top: number[][]; bottom?: number[][] } } {
  const face = (y: number[], gap: number[], sign: number) => y.map((v, i) => (v + sign * gap[i]) * 1e3);
  const top = [face(h.top_plate_y_m, h.top_gap_a_m, 1), face(h.top_plate_y_m, h.top_gap_b_m, -1)];
  const bottom = h.bottom_plate_y_m && h.bottom_gap_a_m && h.bottom_gap_b_m
    ? [face(h.bottom_plate_y_m, h.bottom_gap_a_m, 1), face(h.bottom_plate_y_m, h.bottom_gap_b_m, -1)]
    : undefined;
  // A micrometre: far below any misalignment asked for, far above the rounding of y + gap.
  const same = (a: number[], b: number[]) => a.every((v, i) => Math.abs(v - b[i]) <= 1e-3);
  const faces: Face[] = bottom && !(same(top[0], bottom[0]) && same(top[1], bottom[1]))
    ? [
        { label: "guide A face at the top plate", mm: top[0], ofA: true, colour: 0 },
        { label: "guide B face at the top plate", mm: top[1], ofA: false, colour: 0 },
        { label: "guide A face at the bottom plate", mm: bottom[0], ofA: true, colour: 1 },
        { label: "guide B face at the bottom plate", mm: bottom[1], ofA: false, colour: 1 },
      ]
    : [
        { label: "guide A face", mm: top[0], ofA: true, colour: 6 },
        { label: "guide B face", mm: top[1], ofA: false, colour: 6 },
      ];
  return { faces, byPlate: { top, bottom } };
}

/**
 * The free play in mm over the heights up to `end`: from the lowest face of B to the highest
 * of A, with a quarter of that again on either side to show where the plates go beyond the
 * faces (the report's free-play figure has the same range).
 */
function freePlay(height: number[], faces: Face[], end: number): [number, number] {
  let lo = Infinity;
  let hi = -Infinity;
  for (const f of faces) {
    for (let i = 0; i < height.length && height[i] <= end; i++) {
      if (f.ofA) hi = Math.max(hi, f.mm[i]);
      else lo = Math.min(lo, f.mm[i]);
    }
  }
  const pad = Math.max((hi - lo) / 4, 0.5);
  return [lo - pad, hi + pad];
}

/** The paths plot of `r`; `keepZoom`: a change of view, which keeps an x range the user zoomed to. */
function renderPaths(r: SustainedResult, keepZoom = false): void {
  const paths = $("sustained-paths");
  const before = paths.querySelector<HTMLElement>("figure.plot");
  const shown: [number, number] | undefined =
    keepZoom && before?.dataset.xMin !== undefined ? [Number(before.dataset.xMin), Number(before.dataset.xMax)] : undefined;
  // The x ranges the views opened on (the whole run, the free play's first spans) are theirs;
  // any other range shown is a zoom of the user's, kept.
  const opened: [number, number][] = keepZoom ? JSON.parse(paths.dataset.opened ?? "[]") : [];
  const near = (a: number, b: number) => Math.abs(a - b) <= 1e-9 * Math.max(1, Math.abs(b));
  const zoom = shown && !opened.some(([lo, hi]) => near(shown[0], lo) && near(shown[1], hi)) ? shown : undefined;
  clearPlots(paths);
  const h = r.history;
  $("sustained-paths-view").hidden = !h || h.height_m.length === 0;
  if (!h || h.height_m.length === 0) {
    paths.textContent = "No paths (history points 0).";
    return;
  }
  const c = r.contacts;
  const mm = (a: number[]) => a.map((v) => v * 1e3);
  const { faces, byPlate } = facesOf(h);
  const lines: (number | null)[][] = [mm(h.top_plate_y_m)];
  const labels: Series[] = [{ label: "top plate", values: [], spanGaps: true }];
  if (h.bottom_plate_y_m) {
    lines.push(mm(h.bottom_plate_y_m));
    labels.push({ label: "bottom plate", values: [], spanGaps: true });
  }
  for (const f of faces) {
    lines.push(f.mm);
    labels.push({ label: f.label, values: [], dash: true, spanGaps: true, colour: f.colour });
  }
  // The contacts as points where they start, on the face struck by the plate that struck it
  // (one series per guide).
  const marks: Series[] = [];
  const grids: number[][] = [h.height_m];
  const columns: (number | null)[][][] = [lines];
  for (const [guide, side, colour] of [["A", 0, GUIDE_A], ["B", 1, GUIDE_B]] as const) {
    const at = new Map<number, number>();
    c.start_height_m.forEach((z, i) => {
      const plateFaces = c.plate[i] === "top" ? byPlate.top : byPlate.bottom;
      if (c.guide[i] === guide && plateFaces && !at.has(z)) at.set(z, interpolate(h.height_m, plateFaces[side], z));
    });
    // Heights of one contact series must be distinct and ascending for the join.
    const xs = [...at.keys()].sort((a, b) => a - b);
    if (!xs.length) continue;
    grids.push(xs);
    columns.push([xs.map((z) => at.get(z)!)]);
    marks.push({ label: `contacts on ${guide}`, values: [], marks: "points", colour });
  }
  const joined = join(grids, columns);
  const series = [...labels, ...marks].map((s, i) => ({ ...s, values: joined.values[i] }));
  const view = pathsView();
  const last = h.height_m[h.height_m.length - 1];
  const opening: [number, number] = view === "free-play" ? [0, Math.min(last, FREE_PLAY_SPANS * r.scales.span_m)] : [0, last];
  paths.dataset.view = view;
  const spec: PlotSpec = {
    title: view === "free-play"
      ? "The free play between the guide faces (dashed): the plates crossing it from face to face, contacts marked; beyond a face a plate is in contact"
      : "Plates' lateral positions (towards guide A positive) against height, the guide faces dashed, contacts marked",
    xLabel: "height hoisted since the first impact [m]",
    xLabelShort: "height hoisted [m]",
    yLabel: "mm",
    x: joined.x,
    series,
    xWindow: zoom ?? (view === "free-play" ? opening : undefined),
    yRange: view === "free-play" ? freePlay(h.height_m, faces, opening[1]) : undefined,
  };
  drawPlots(paths, [spec]);
  // uPlot fits x to the data exactly.
  if (!zoom) paths.dataset.opened = JSON.stringify([...opened, spec.xWindow ?? [joined.x[0], joined.x[joined.x.length - 1]]]);
}

function renderPlots(r: SustainedResult): void {
  const envelopes = $("sustained-envelopes");
  const regime = $("sustained-regime");
  for (const p of [envelopes, regime]) clearPlots(p);
  renderPaths(r);

  const specs: PlotSpec[] = [];
  const b = r.envelopes.buntons;
  if (b.level.length) {
    specs.push({
      title: "Largest bunton force per bunton level (level 0: the bunton below the first impact)",
      xLabel: "height of the level above level 0 [m]",
      yLabel: "kN",
      x: b.height_m,
      series: [
        { label: "guide A", values: b.guide_a_max_bunton_force_n.map((v) => v / 1e3), marks: "both", colour: GUIDE_A },
        { label: "guide B", values: b.guide_b_max_bunton_force_n.map((v) => v / 1e3), marks: "both", colour: GUIDE_B },
      ],
    });
  }
  const sp = r.envelopes.spans;
  if (sp.span.length) {
    specs.push({
      title: "Largest bending moment per span",
      xLabel: "span (0: the span of the first impact)",
      yLabel: "kN·m",
      x: sp.span,
      series: [
        { label: "guide A", values: sp.guide_a_max_bending_moment_n_m.map((v) => v / 1e3), marks: "both", colour: GUIDE_A },
        { label: "guide B", values: sp.guide_b_max_bending_moment_n_m.map((v) => v / 1e3), marks: "both", colour: GUIDE_B },
      ],
    });
  }
  if (specs.length) drawPlots(envelopes, specs);
  else envelopes.textContent = "No contacts.";

  const g = r.regime;
  const regimeSpecs: PlotSpec[] = [];
  const rm = g.return_map;
  if (rm.impact_velocity_m_s.length) {
    // uPlot wants ascending x: the pairs sorted by contact n's velocity (a scatter either way).
    const order = rm.impact_velocity_m_s.map((_, i) => i).sort((i, j) => rm.impact_velocity_m_s[i] - rm.impact_velocity_m_s[j]);
    const x = order.map((i) => rm.impact_velocity_m_s[i]);
    regimeSpecs.push({
      title: "Return map: impact velocity of contact n+1 against contact n",
      xLabel: "impact velocity of contact n [m/s]",
      yLabel: "contact n+1 [m/s]",
      x,
      series: [
        { label: "contacts", values: order.map((i) => rm.next_impact_velocity_m_s[i]), marks: "points" },
        { label: "n+1 = n", values: x, dash: true, colour: 6 },
      ],
    });
  }
  if (g.kinetic_energy_j.length) {
    // In order of the contacts' ends (overlapping contacts end out of their start order).
    const order = g.end_height_m.map((_, i) => i).sort((i, j) => g.end_height_m[i] - g.end_height_m[j]);
    regimeSpecs.push({
      title: `Lateral kinetic energy after each contact (${g.classification})`,
      xLabel: "height at the contact's end [m]",
      yLabel: "kJ",
      x: order.map((i) => g.end_height_m[i]),
      series: [{ label: "energy", values: order.map((i) => g.kinetic_energy_j[i] / 1e3), marks: "both" }],
    });
  }
  if (regimeSpecs.length) drawPlots(regime, regimeSpecs);
  else regime.textContent = "No contacts.";
}

/** Rows of the contact table shown on the page (all of them in the downloads). */
const CONTACT_ROWS = 20;

function renderContacts(r: SustainedResult): void {
  const c = r.contacts;
  const n = c.guide.length;
  const rows: (string | number)[][] = [];
  for (let i = 0; i < Math.min(n, CONTACT_ROWS); i++) {
    rows.push([
      String(i + 1), c.guide[i], c.plate[i], c.start_height_m[i], c.end_height_m[i], String(c.span[i]),
      c.impact_velocity_m_s[i], c.rebound_velocity_m_s[i], c.max_skip_force_n[i] / 1e3, c.max_bunton_force_n[i] / 1e3,
      String(c.bunton_level[i]), c.max_bending_moment_n_m[i] / 1e3, c.max_penetration_m[i] * 1e3, c.contact_time_s[i] * 1e3,
      c.ended[i] ? "yes" : "no: cut at the run's end",
    ]);
  }
  const caption = n > CONTACT_ROWS ? `The first ${CONTACT_ROWS} of ${n} contacts (all of them in the downloads)` : `${n} contact${n === 1 ? "" : "s"}`;
  $("sustained-contacts").replaceChildren(
    ctx.table(caption, ["#", "guide", "plate", "start [m]", "end [m]", "span", "impact [m/s]", "rebound [m/s]", "skip force [kN]", "bunton force [kN]", "bunton level", "bending moment [kN·m]", "penetration [mm]", "contact time [ms]", "ended"], rows),
  );
}

async function downloadCsv(): Promise<void> {
  const r = current.result;
  if (!r || (!current.body && !current.jobId)) return;
  try {
    ctx.save(`shaftslam-sustained-${r.id}.csv`, "text/csv", await ctx.csv(current.body ?? {}, current.jobId));
  } catch (e) {
    $("sustained-status").textContent = `CSV failed: ${String(e)}`;
  }
}

// ---------------------------------------------------------------- start

export function initSustained(context: SustainedContext): void {
  ctx = context;
  buildFields($("sustained-skip"), SKIP, "u");
  buildFields($("sustained-physical"), PHYSICAL, "u");
  buildFields($("sustained-run"), RUN, "u");
  buildFields($("misalignment-generated"), GENERATED, "u");
  buildFields($("misalignment-table"), TABLE, "u");
  buildFields($("sustained-option-fields"), OPTIONS, "u");
  buildFields($("monte-carlo-fields"), MONTE_CARLO, "mc");
  const preset = $("sustained-preset") as HTMLSelectElement;
  preset.append(new Option("(choose a preset)", ""));
  for (const p of PRESETS) preset.append(Object.assign(new Option(p.label, p.id), { title: p.title }));
  preset.addEventListener("change", () => {
    const p = PRESETS.find((x) => x.id === preset.value);
    if (p) writeSustained(structuredClone(p.body));
  });
  for (const r of document.querySelectorAll<HTMLInputElement>('input[name="misalignment"]')) r.addEventListener("change", () => setMisalignmentMode(misalignmentMode()));
  for (const r of document.querySelectorAll<HTMLInputElement>('input[name="sustained-paths-view"]'))
    r.addEventListener("change", () => { if (current.result) renderPaths(current.result, true); });
  $("sustained-form").addEventListener("submit", (e) => {
    e.preventDefault();
    void run(readSustained());
  });
  $("sustained-copy").addEventListener("click", () => {
    const input = $("sustained-link") as HTMLInputElement;
    input.select();
    void navigator.clipboard?.writeText(input.value).catch(() => undefined);
  });
  $("sustained-json").addEventListener("click", () => { if (current.result) ctx.save(`shaftslam-sustained-${current.result.id}.json`, "application/json", JSON.stringify(current.result, null, 2)); });
  $("sustained-csv").addEventListener("click", () => void downloadCsv());
  $("monte-carlo-form").addEventListener("submit", (e) => {
    e.preventDefault();
    void runMonteCarlo(readMonteCarlo());
  });
  $("monte-carlo-json").addEventListener("click", () => { if (study.result) ctx.save(`shaftslam-monte-carlo-${study.result.id}.json`, "application/json", JSON.stringify(study.result, null, 2)); });
  $("monte-carlo-csv").addEventListener("click", () => void downloadMonteCarloCsv());
  writeMonteCarlo({ ...MONTE_CARLO_START, run: undefined });
  preset.value = PRESETS[0].id;
  writeSustained(structuredClone(PRESETS[0].body));
}
