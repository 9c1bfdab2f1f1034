// The shaftslam front-end: a case form, one event's summary and plots, the static curves,
// and studies (run at once, or as jobs with live progress). It talks to the API through
// openapi-fetch with types generated from openapi/openapi.json (src/api.d.ts), so it is the
// first user of those types: a change of the API that breaks it fails `tsc --strict`.

import createClient from "openapi-fetch";
import type { components, paths } from "./api";
import {
  buildCaseForm,
  buildFields,
  clearErrors,
  getAt,
  mode,
  nonNumbers,
  readCase,
  readControls,
  setMode,
  showErrors,
  writeCase,
  type FieldDef,
  type FieldProblem,
} from "./form";
import { clearPlots, format, plots as drawPlots, watchSizes, type PlotSpec, type Series } from "./plot";
import { PRESETS, type CaseDoc } from "./presets";
import { initSustained, markStale, runMonteCarloBody, runSustainedBody, showMonteCarlo, showSustained, writeMonteCarlo, writeSustained, type MonteCarloResult, type SustainedResult } from "./sustained";

type Schemas = components["schemas"];
type SimulationResult = Schemas["SimulationResult"];
type Problem = Schemas["Problem"];
type JobStatus = Schemas["JobStatus"];
// The chapter-4 study results (a job's result document may also be a sustained run or its Monte Carlo).
type StudyResult = Schemas["ImpactSweepResult"] | Schemas["WorstCaseResult"] | Schemas["ParametricResult"];
type Case = Schemas["Case"];
type StudyKind = Schemas["StudyKind"];

/** The API's root: the page's own directory, so the page also works behind a path prefix. */
const BASE = new URL(".", location.href).href.replace(/\/$/, "");

/** When the last result had arrived whole (performance.now()), for the plot timing. */
let answeredAt = 0;
const api = createClient<paths>({ baseUrl: BASE });

const $ = <T extends HTMLElement = HTMLElement>(id: string): T => document.getElementById(id) as T;

/** What the page shows now, for downloads and links. */
const current: { result?: SimulationResult; case?: CaseDoc; study?: StudyResult; studyBody?: Record<string, unknown>; studyKind?: StudyKind; studyJobId?: string; jobId?: string; jobKind?: StudyKind } = {};

/** What a test or a person timing the page can read. */
interface Timings {
  /** From the whole answer arriving to every history plot drawn and painted, ms. */
  plotMs: number;
  /** From the answer arriving to the result parsed and its summary shown, ms. */
  parsedMs: number;
  /** The plotting alone (uPlot construction and first draw), ms. */
  drawMs: number;
  points: number;
}
declare global {
  interface Window {
    shaftslam: { timings?: Timings; ready: boolean };
  }
}
window.shaftslam = { ready: false };

// ---------------------------------------------------------------- problems

function isProblem(v: unknown): v is Problem {
  return typeof v === "object" && v !== null && "status" in v && "title" in v;
}

/** A problem read as text (`parseAs: "text"`) back into its document. */
function parseProblem(error: unknown): unknown {
  if (typeof error !== "string") return error;
  try {
    return JSON.parse(error) as unknown;
  } catch {
    return error;
  }
}

function problemText(p: Problem): string {
  return `${p.title} (${p.status}): ${p.detail}`;
}

function fieldProblems(p: Problem): FieldProblem[] {
  return (p.errors ?? []).map((e) => ({ pointer: e.pointer, message: e.message, allowed: e.allowed, value: e.value }));
}

// ---------------------------------------------------------------- single event

async function runCase(doc: CaseDoc): Promise<void> {
  const status = $("run-status");
  const form = $("case-form");
  clearErrors(form, $("form-errors"));
  const notNumbers = nonNumbers(form);
  if (notNumbers.length) {
    status.textContent = "Some fields are not numbers.";
    showErrors(form, $("form-errors"), `${notNumbers.length} field${notNumbers.length > 1 ? "s" : ""} to correct`, notNumbers);
    return;
  }
  status.textContent = "Computing…";
  $("run").setAttribute("aria-busy", "true");
  try {
    // The form sends what the person typed (text where a number does not parse) so that the
    // server's problem names the field; the document type cannot say that, hence the cast.
    // As text: the plot timing starts when the whole answer has arrived, before it is parsed.
    const { data, error, response } = await api.POST("/v1/simulations", { body: doc as Case, parseAs: "text" });
    if (data !== undefined && response.ok) {
      answeredAt = performance.now();
      // Read as text (see above), so typed string: it is the JSON result document.
      const result = JSON.parse(data) as SimulationResult;
      status.textContent = `Computed (${response.headers.get("x-cache") === "hit" ? "from the cache" : "new"}).`;
      await showResult(result, doc, response.headers.get("x-cache") ?? "");
      // On a phone the results are below the form: bring them into view.
      if (window.matchMedia("(max-width: 900px)").matches) $("results").scrollIntoView({ block: "start" });
      return;
    }
    reportProblem(parseProblem(error), response, form, $("form-errors"), status);
  } catch (e) {
    status.textContent = `The service did not answer: ${String(e)}`;
  } finally {
    $("run").removeAttribute("aria-busy");
  }
}

function reportProblem(error: unknown, response: Response, form: HTMLElement, box: HTMLElement, status: HTMLElement, map?: (p: string) => string[]): void {
  if (isProblem(error)) {
    const problems = fieldProblems(error);
    status.textContent = problemText(error);
    if (problems.length) showErrors(form, box, `${error.title}: ${problems.length} field${problems.length > 1 ? "s" : ""} to correct`, problems, map);
    else showErrors(form, box, problemText(error), []);
  } else {
    status.textContent = `Unexpected answer ${response.status} ${response.statusText}`;
  }
}

const SUMMARY_ROWS: { key: string; label: string; si?: string; siUnit?: string; scale?: number; where?: string }[] = [
  { key: "rebound_position", label: "Rebound position (skip leaves the guide)", si: "rebound_position_m", siUnit: "m" },
  { key: "contact_time", label: "Contact time", si: "contact_time_s", siUnit: "s" },
  { key: "rebound_velocity", label: "Rebound velocity", si: "rebound_velocity_m_s", siUnit: "m/s" },
  { key: "rebound_velocity_ratio", label: "Rebound / impact velocity" },
  { key: "max_displacement", label: "Max displacement", si: "max_displacement_m", siUnit: "m", where: "max_displacement" },
  { key: "max_skip_force", label: "Max skip force", si: "max_skip_force_n", siUnit: "kN", scale: 1e-3, where: "max_skip_force" },
  { key: "max_bunton_force", label: "Max bunton force", si: "max_bunton_force_n", siUnit: "kN", scale: 1e-3, where: "max_bunton_force" },
  { key: "max_bending_moment", label: "Max bending moment", si: "max_bending_moment_n_m", siUnit: "kN·m", scale: 1e-3, where: "max_bending_moment" },
  { key: "max_axial_tension", label: "Max axial tension", si: "max_axial_tension_n", siUnit: "kN", scale: 1e-3, where: "max_axial_tension" },
];

function cell(tr: HTMLTableRowElement, text: string, attrs: Record<string, string> = {}): HTMLTableCellElement {
  const td = document.createElement("td");
  td.textContent = text;
  for (const [k, v] of Object.entries(attrs)) td.setAttribute(k, v);
  tr.append(td);
  return td;
}

function renderSummary(r: SimulationResult): void {
  // The SI columns only for a physical case.
  $("summary").classList.toggle("no-si", !r.summary_si);
  const body = $("summary").querySelector("tbody")!;
  body.replaceChildren();
  const s = r.summary as unknown as Record<string, number>;
  const si = r.summary_si as unknown as Record<string, number> | null | undefined;
  for (const row of SUMMARY_ROWS) {
    const tr = document.createElement("tr");
    const th = document.createElement("th");
    th.scope = "row";
    th.textContent = row.label;
    tr.append(th);
    if (si && row.si && si[row.si] !== undefined) {
      const v = si[row.si] * (row.scale ?? 1);
      cell(tr, `${format(v)} ${row.siUnit}`, { "data-testid": `si-${row.key}`, "data-value": String(si[row.si]) });
    } else cell(tr, "–");
    const whereSi = row.where && r.summary_si ? r.summary_si.locations[row.where as keyof Schemas["MaximaLocationsSi"]] : undefined;
    cell(tr, whereSi ? `t = ${format(whereSi.time_s)} s, x = ${format(whereSi.position_m)} m` : "–");
    cell(tr, format(s[row.key]), { "data-testid": `nd-${row.key}`, "data-value": String(s[row.key]) });
    const where = row.where ? r.summary.locations[row.where as keyof Schemas["MaximaLocations"]] : undefined;
    cell(tr, where ? `τ = ${format(where.tau)}, ξ = ${format(where.xi)}` : "–");
    body.append(tr);
  }
}

/** Draws the five histories (thesis figs 3.3–3.6) against position or time, SI or not. */
function renderHistories(r: SimulationResult): number {
  const parent = $("plots");
  clearPlots(parent);
  const h = r.history;
  if (!h || h.tau.length === 0) {
    parent.textContent = "No histories (history points 0).";
    return 0;
  }
  // A dimensionless case has no SI histories: its plots are dimensionless, and say so.
  const siRadio = document.querySelector<HTMLInputElement>('input[name="plot-units"][value="si"]')!;
  // SI again for a physical case after a dimensionless one (the person did not choose otherwise).
  if (siRadio.disabled && r.history_si) siRadio.checked = true;
  siRadio.disabled = !r.history_si;
  if (!r.history_si) document.querySelector<HTMLInputElement>('input[name="plot-units"][value="dimensionless"]')!.checked = true;
  const against = (document.querySelector<HTMLInputElement>('input[name="plot-x"]:checked')?.value ?? "position") as "position" | "time";
  const si = (document.querySelector<HTMLInputElement>('input[name="plot-units"]:checked')?.value ?? "si") === "si" && !!r.history_si;
  const hs = r.history_si;
  let x: number[];
  let xLabel: string;
  if (si && hs) {
    x = against === "position" ? hs.position_m : hs.time_s;
    xLabel = against === "position" ? "height above bunton below impact [m]" : "time after impact [s]";
  } else {
    x = against === "position" ? h.xi : h.tau;
    xLabel = against === "position" ? "ξ [spans]" : "τ";
  }
  const kN = (a: number[]) => a.map((v) => v / 1e3);
  const specs: [string, string, Series[]][] =
    si && hs
      ? [
          ["Corner displacement", "m", [{ label: "displacement", values: hs.displacement_m }, { label: "guide part", values: hs.guide_displacement_m, dash: true }, { label: "bunton part", values: hs.bunton_displacement_m, dash: true }]],
          ["Skip force", "kN", [{ label: "skip force", values: kN(hs.skip_force_n) }]],
          ["Bunton forces", "kN", [{ label: "bunton below", values: kN(hs.bunton_force_below_n) }, { label: "bunton above", values: kN(hs.bunton_force_above_n) }]],
          ["Bending moment at the load point", "kN·m", [{ label: "bending moment", values: kN(hs.bending_moment_n_m) }]],
          ["Induced axial tension", "kN", [{ label: "axial tension", values: kN(hs.axial_tension_n) }]],
        ]
      : [
          ["Corner displacement Y", "–", [{ label: "Y", values: h.displacement }, { label: "guide part", values: h.guide_displacement, dash: true }, { label: "bunton part", values: h.bunton_displacement, dash: true }]],
          ["Skip force T̄", "–", [{ label: "T̄", values: h.skip_force }]],
          ["Bunton forces", "–", [{ label: "below", values: h.bunton_force_below }, { label: "above", values: h.bunton_force_above }]],
          ["Bending moment", "–", [{ label: "M̄", values: h.bending_moment }]],
          ["Induced axial tension ratio q", "–", [{ label: "q", values: h.axial_tension }]],
        ];
  const t0 = performance.now();
  drawPlots(parent, specs.map(([title, yLabel, series]) => ({ title, xLabel, yLabel, x, series })));
  return performance.now() - t0;
}

async function renderForceDeflection(doc: CaseDoc): Promise<void> {
  const parent = $("fd-plot");
  clearPlots(parent);
  const physical = doc.physical as Record<string, unknown> | undefined;
  const dimensionless = doc.dimensionless as Record<string, unknown> | undefined;
  const xi = Number(getAt(doc, physical ? "/physical/impact_position" : "/dimensionless/xi0"));
  const terms = getAt(doc, "/solver/fourier_terms");
  const body: Record<string, unknown> = physical
    ? { physical }
    : { dimensionless: { r: dimensionless?.r, k_bar: dimensionless?.k_bar ?? null, p: dimensionless?.p } };
  if (Number.isFinite(xi) && xi >= 0 && xi <= 1) body.xi = xi;
  if (terms !== undefined) body.fourier_terms = terms;
  // Built from the form's case (already accepted by the service).
  const { data, error } = await api.POST("/v1/force-deflection", { body: body as Schemas["ForceDeflectionRequest"] });
  if (!data) {
    parent.textContent = isProblem(error) ? problemText(error) : "The static curves could not be computed.";
    return;
  }
  const curve = data as Schemas["ForceDeflectionCurve"];
  const first = curve.curves[0];
  const si = !!first?.displacement_m && !!first?.force_n;
  const x = si ? first.displacement_m! : first.displacement;
  const names: Record<string, string> = { secondary_stiffening: "secondary stiffening", linear: "linear", linear_continuity: "linear × continuity" };
  const series = curve.curves.map((c) => ({
    label: `${names[c.model] ?? c.model}${c.model === "linear_continuity" ? ` ${format(c.continuity_factor)}` : ""}`,
    values: si ? c.force_n!.map((v) => v / 1e3) : c.force,
  }));
  drawPlots(parent, [{ title: `Static force–deflection at ξ = ${format(curve.xi)}, p = ${format(curve.p)}`, xLabel: si ? "displacement [m]" : "displacement Y", yLabel: si ? "kN" : "T̄", x, series }]);
}

async function showResult(r: SimulationResult, doc: CaseDoc, cache: string): Promise<void> {
  current.result = r;
  current.case = doc;
  $("results-empty").hidden = true;
  $("result").hidden = false;
  $("result-id").textContent = r.id;
  $("result-engine").textContent = r.engine_version;
  $("engine-version").textContent = r.engine_version;
  $("result-cache").textContent = cache === "hit" ? "from the cache" : cache === "miss" ? "computed now" : cache || "–";
  const link = shareLink(r.id, doc);
  ($("share-link") as HTMLInputElement).value = link;
  history.replaceState(null, "", link);
  ($("report-link") as HTMLAnchorElement).href = `${BASE}/v1/simulations/${encodeURIComponent(r.id)}/report`;
  const warnings = $("warnings");
  warnings.replaceChildren(...r.warnings.map((w) => Object.assign(document.createElement("li"), { textContent: w })));
  renderSummary(r);
  const parsedMs = performance.now() - answeredAt;
  const drawMs = renderHistories(r);
  // Drawn once the browser has painted the frame with the plots.
  await new Promise((resolve) => requestAnimationFrame(resolve));
  const plotMs = performance.now() - answeredAt;
  const points = r.history?.tau.length ?? 0;
  window.shaftslam.timings = { plotMs, parsedMs, drawMs, points };
  $("plot-time").textContent = points ? `(${points} points plotted ${Math.round(plotMs)} ms after the answer arrived)` : "";
  await renderForceDeflection(doc);
}

// ---------------------------------------------------------------- links

function b64url(s: string): string {
  const bytes = new TextEncoder().encode(s);
  let bin = "";
  for (const b of bytes) bin += String.fromCharCode(b);
  return btoa(bin).replace(/\+/g, "-").replace(/\//g, "_").replace(/=+$/, "");
}

function unb64url(s: string): string {
  const bin = atob(s.replace(/-/g, "+").replace(/_/g, "/"));
  return new TextDecoder().decode(Uint8Array.from(bin, (c) => c.charCodeAt(0)));
}

/** A link that reopens result `id`, and recomputes it from `doc` if it was evicted. */
function shareLink(id: string, doc: CaseDoc): string {
  const url = new URL(location.href);
  url.hash = `result=${encodeURIComponent(id)}&case=${b64url(JSON.stringify(doc))}`;
  return url.href;
}

async function openFromHash(): Promise<void> {
  const params = new URLSearchParams(location.hash.slice(1));
  const job = params.get("job");
  if (job) {
    const kind = (params.get("kind") ?? "impact-sweep") as StudyKind;
    let body: Record<string, unknown> | undefined;
    try {
      const carried = params.get("body");
      body = carried ? (JSON.parse(unb64url(carried)) as Record<string, unknown>) : undefined;
    } catch {
      body = undefined;
    }
    if (body && kind === "sustained-slamming") writeSustained(body);
    if (body && kind === "sustained-monte-carlo") writeMonteCarlo(body);
    await followJob(job, kind, undefined, body);
    return;
  }
  // A shared sustained run or Monte Carlo study: its forms filled in, then run (from the cache
  // while the service keeps it).
  const shared: [string, (b: Record<string, unknown>) => void, (b: Record<string, unknown>) => Promise<void>, string, string][] = [
    ["sustained", writeSustained, runSustainedBody, "sustained-status", "run"],
    ["monte-carlo", writeMonteCarlo, runMonteCarloBody, "monte-carlo-status", "study"],
  ];
  for (const [param, write, runBody, statusId, what] of shared) {
    const encoded = params.get(param);
    if (!encoded) continue;
    try {
      const body = JSON.parse(unb64url(encoded)) as Record<string, unknown>;
      write(body);
      $("sustained").scrollIntoView({ block: "start" });
      await runBody(body);
    } catch (e) {
      $(statusId).textContent = `The shared ${what} could not be read: ${String(e)}`;
    }
    return;
  }
  const study = params.get("study") as StudyKind | null;
  const studyBody = params.get("body");
  if (study && studyBody && study in STUDY_PATHS) {
    try {
      const body = JSON.parse(unb64url(studyBody)) as Record<string, unknown>;
      if (body.base) writeCase(body.base as CaseDoc);
      ($("study-kind") as HTMLSelectElement).value = study;
      $("study-kind").dispatchEvent(new Event("change"));
      await runStudyBody(study, body);
    } catch (e) {
      $("study-status").textContent = `The shared study could not be read: ${String(e)}`;
    }
    return;
  }
  const id = params.get("result");
  if (!id) return;
  let doc: CaseDoc | undefined;
  try {
    const c = params.get("case");
    if (c) doc = JSON.parse(unb64url(c)) as CaseDoc;
  } catch {
    doc = undefined;
  }
  if (doc) writeCase(doc);
  const status = $("run-status");
  status.textContent = "Opening the shared result…";
  const { data, response } = await api.GET("/v1/simulations/{id}", { params: { path: { id } }, parseAs: "text" });
  if (data !== undefined && response.ok) {
    answeredAt = performance.now();
    // JSON was asked for (today's document also lists CSV for this 200).
    status.textContent = "Opened the shared result.";
    await showResult(JSON.parse(data) as SimulationResult, doc ?? {}, response.headers.get("x-cache") ?? "stored");
  } else if (response.status === 404 && doc) {
    status.textContent = "The result is no longer stored: computing it again from the link's case…";
    await runCase(doc);
  } else {
    status.textContent = `The shared result ${id} could not be opened (${response.status}).`;
  }
}

// ---------------------------------------------------------------- downloads

function save(name: string, type: string, text: string): void {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = document.createElement("a");
  a.href = url;
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}

/**
 * CSV by plain fetch: today the CSV shares the JSON operations (`Accept: text/csv`), which
 * openapi-fetch would parse as JSON; the lead moves it to operations of its own.
 */
async function fetchCsv(path: string, init: RequestInit = {}): Promise<string> {
  const res = await fetch(BASE + path, { ...init, headers: { ...(init.headers ?? {}), accept: "text/csv" } });
  if (!res.ok) throw new Error(`${res.status} ${res.statusText}`);
  return res.text();
}

async function downloadResultCsv(): Promise<void> {
  const r = current.result;
  if (!r) return;
  try {
    let csv: string;
    try {
      csv = await fetchCsv(`/v1/simulations/${encodeURIComponent(r.id)}`);
    } catch {
      csv = await fetchCsv("/v1/simulations", { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(current.case) });
    }
    save(`shaftslam-${r.id}.csv`, "text/csv", csv);
  } catch (e) {
    $("run-status").textContent = `CSV failed: ${String(e)}`;
  }
}

async function downloadStudyCsv(): Promise<void> {
  const s = current.study;
  if (!s) return;
  try {
    const csv = current.studyJobId
      ? await fetchCsv(`/v1/jobs/${encodeURIComponent(current.studyJobId)}/result`)
      : await fetchCsv(`/v1/studies/${current.studyKind}`, { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(current.studyBody) });
    save(`shaftslam-study-${s.id}.csv`, "text/csv", csv);
  } catch (e) {
    $("study-status").textContent = `CSV failed: ${String(e)}`;
  }
}

// ---------------------------------------------------------------- studies

/** The SI unit of each target's `value_si`. */
const TARGET_UNITS: Record<Schemas["Target"], string> = { bunton_force: "N", skip_force: "N", bending_moment: "N·m", displacement: "m", rebound_velocity: "m/s" };

const TARGETS: Schemas["Target"][] = ["bunton_force", "rebound_velocity", "skip_force", "bending_moment", "displacement"];
const PARAMETERS: Schemas["ParametricParameter"][] = ["effective_mass_kg", "midspan_stiffness_n_per_m", "bunton_stiffness_n_per_m", "span_m", "hoisting_speed_m_s", "axial_spring_stiffness_n_per_m"];

const STUDY_FIELDS: (FieldDef & { kinds: StudyKind[] })[] = [
  { pointer: "/p_values", label: "Axial load ratios p", kind: "list", value: "0, 0.3, 0.6, 0.9", help: "comma-separated", kinds: ["impact-sweep", "worst-case", "parametric"] },
  { pointer: "/xi0/start", label: "ξ0 from", unit: "spans", value: "0", kinds: ["impact-sweep"] },
  { pointer: "/xi0/stop", label: "ξ0 to", unit: "spans", value: "0.95", kinds: ["impact-sweep"] },
  { pointer: "/xi0/step", label: "ξ0 step", unit: "spans", value: "0.05", kinds: ["impact-sweep"] },
  { pointer: "/parameter", label: "Parameter", kind: "select", options: PARAMETERS, value: "effective_mass_kg", kinds: ["parametric"] },
  { pointer: "/values/start", label: "From", value: "3000", kinds: ["parametric"] },
  { pointer: "/values/stop", label: "To", value: "12000", kinds: ["parametric"] },
  { pointer: "/values/points", label: "Points", value: "10", kinds: ["parametric"] },
  { pointer: "/search/scan_points", label: "Search: scan points", help: "default of the service", kinds: ["worst-case", "parametric"] },
  { pointer: "/search/refine", label: "Search: refinements", kinds: ["worst-case", "parametric"] },
  { pointer: "/search/tolerance", label: "Search: tolerance in ξ0", kinds: ["worst-case", "parametric"] },
  { pointer: "/amplification", label: "Amplification over p = 0", kind: "checkbox", value: "true", kinds: ["impact-sweep", "worst-case", "parametric"] },
  { pointer: "/compare_with/continuity_factor", label: "Compare with the linear guide × (continuity factor)", help: "blank: no comparison; SDRC used 1.9", value: "1.9", kinds: ["impact-sweep", "worst-case", "parametric"] },
  { pointer: "/async", label: "Run as a job (progress, cancel)", kind: "checkbox", kinds: ["impact-sweep", "worst-case", "parametric"] },
];

function buildStudyForm(): void {
  const parent = $("study-fields");
  const kindRow = document.createElement("div");
  kindRow.className = "row";
  kindRow.innerHTML = `<label for="study-kind">Study</label><select id="study-kind">
    <option value="impact-sweep">Impact sweep: every summary over ξ0 for each p (figs 4.1–4.11)</option>
    <option value="worst-case">Worst case: the impact position maximising each target</option>
    <option value="parametric">Parametric: one parameter over a range, each at its worst ξ0</option></select>`;
  parent.append(kindRow);
  buildFields(parent, STUDY_FIELDS, "s");
  const targets = document.createElement("fieldset");
  targets.dataset.pointer = "/targets";
  targets.dataset.kinds = "worst-case parametric";
  targets.innerHTML = `<legend>Targets</legend>` + TARGETS.map((t, i) => `<label><input type="checkbox" name="target" value="${t}"${i < 2 ? " checked" : ""}> ${t.replace(/_/g, " ")}</label>`).join(" ");
  parent.append(targets);
  for (const def of STUDY_FIELDS) {
    const row = parent.querySelector<HTMLElement>(`[data-field="${def.pointer}"]`);
    if (row) row.dataset.kinds = def.kinds.join(" ");
  }
  const kind = $("study-kind") as HTMLSelectElement;
  const update = () => {
    for (const el of parent.querySelectorAll<HTMLElement>("[data-kinds]")) el.hidden = !el.dataset.kinds!.split(" ").includes(kind.value);
  };
  kind.addEventListener("change", update);
  update();
}

/**
 * The study's base: the form's case without its impact position and history, and without its
 * axial load when the study names its own p values (the service takes one or the other).
 */
function studyBase(withPValues: boolean): CaseDoc {
  const doc = readCase();
  delete doc.history;
  const inner = doc[mode()] as Record<string, unknown>;
  for (const key of ["impact_position", "impact_height_m", "xi0"]) delete inner[key];
  if (withPValues) for (const key of ["axial_load_ratio", "axial_force_n", "p"]) delete inner[key];
  return doc;
}

function readStudy(): { kind: StudyKind; body: Record<string, unknown> } {
  const kind = ($("study-kind") as HTMLSelectElement).value as StudyKind;
  const body: Record<string, unknown> = {};
  const fields = $("study-fields");
  const visible = [...fields.querySelectorAll<HTMLElement>("[data-kinds]")].filter((el) => !el.hidden);
  for (const el of visible) readControls(el, body);
  body.base = studyBase(body.p_values !== undefined);
  if (kind !== "impact-sweep") {
    body.targets = [...fields.querySelectorAll<HTMLInputElement>('input[name="target"]:checked')].map((i) => i.value);
  }
  return { kind, body };
}

const STUDY_PATHS = {
  "impact-sweep": "/v1/studies/impact-sweep",
  "worst-case": "/v1/studies/worst-case",
  parametric: "/v1/studies/parametric",
} as const;

/** Study pointers name the base under `/base`: those are the case form's fields. */
function studyPointer(p: string): string[] {
  return p.startsWith("/base") ? [p.slice(5)] : [p];
}

async function runStudy(): Promise<void> {
  const { kind, body } = readStudy();
  await runStudyBody(kind, body);
}

async function runStudyBody(kind: StudyKind, body: Record<string, unknown>): Promise<void> {
  const status = $("study-status");
  const studyForm = $("study-form");
  clearErrors(studyForm, $("study-errors"));
  clearErrors($("case-form"), $("form-errors"));
  status.textContent = "Running the study…";
  $("job").hidden = true;
  try {
    // The request types differ per kind; the body was read from the study form (text where a
    // number does not parse, for the server to judge): cast.
    const { data, error, response } = await api.POST(STUDY_PATHS[kind as keyof typeof STUDY_PATHS], { body: body as never });
    if (response.status === 202) {
      const job = data as unknown as JobStatus;
      await followJob(job.id, kind, job);
      return;
    }
    if (data !== undefined && response.ok) {
      current.studyJobId = undefined;
      current.studyBody = body;
      current.studyKind = kind;
      status.textContent = `Done (${response.headers.get("x-cache") === "hit" ? "from the cache" : "computed now"}).`;
      // A link that runs the same study again (a cache hit while the service keeps it).
      const url = new URL(location.href);
      url.hash = `study=${kind}&body=${b64url(JSON.stringify(body))}`;
      history.replaceState(null, "", url.href);
      // JSON was asked for; today's type is `result | string` (JSON or CSV).
      showStudy(data as StudyResult, kind);
      return;
    }
    if (isProblem(error) && (error.errors ?? []).some((e) => e.pointer.startsWith("/base"))) {
      // The base's fields are the case form's.
      const base = fieldProblems(error).filter((e) => e.pointer.startsWith("/base"));
      const rest = fieldProblems(error).filter((e) => !e.pointer.startsWith("/base"));
      showErrors($("case-form"), $("form-errors"), `${error.title}: the study's base case`, base, studyPointer);
      if (rest.length) showErrors(studyForm, $("study-errors"), error.title, rest);
      status.textContent = problemText(error);
    } else {
      reportProblem(error, response, studyForm, $("study-errors"), status);
    }
  } catch (e) {
    status.textContent = `The service did not answer: ${String(e)}`;
  }
}

let polling: { id: string; stop: boolean } | null = null;

/** Shows a job's progress until it ends, then its result; the cancel button deletes it. */
async function followJob(id: string, kind: StudyKind, first?: JobStatus, body?: Record<string, unknown>): Promise<void> {
  if (polling) polling.stop = true;
  const me = { id, stop: false };
  polling = me;
  // The job the progress bar follows (and cancels); a study's job is also the study shown's.
  current.jobId = id;
  current.jobKind = kind;
  const sustained = kind === "sustained-slamming";
  // A sustained run and its Monte Carlo study belong to the sustained panel.
  const sustainedPanel = sustained || kind === "sustained-monte-carlo";
  if (!sustainedPanel) {
    current.studyJobId = id;
    current.studyKind = kind;
  }
  const status = $(statusOf(kind));
  // The page's one progress bar, right under the form that started the job (its button and
  // status line), in view: at a desktop's width the sustained panel's results column starts
  // far above the Monte Carlo form (and above the end of the long run form).
  const box = $("job");
  $(sustained ? "sustained-form" : kind === "sustained-monte-carlo" ? "monte-carlo-form" : "study-form").after(box);
  box.hidden = false;
  // (Scrolled into view once its first state is written in, which makes it its height.)
  let shown = false;
  const what = sustained ? "The run" : kind === "sustained-monte-carlo" ? "The Monte Carlo study" : "The study";
  $("job-id").textContent = id;
  const progress = $("job-progress") as HTMLProgressElement;
  const url = new URL(location.href);
  // The request rides along when known, so that the link also restores the form.
  url.hash = `job=${encodeURIComponent(id)}&kind=${kind}` + (body ? `&body=${b64url(JSON.stringify(body))}` : "");
  history.replaceState(null, "", url.href);
  let job = first;
  for (;;) {
    if (me.stop) return;
    if (!job) {
      const { data, error, response } = await api.GET("/v1/jobs/{id}", { params: { path: { id } } });
      if (!data) {
        status.textContent = isProblem(error) ? problemText(error) : `Job status failed (${response.status})`;
        $("job-cancel").hidden = true;
        return;
      }
      job = data;
    }
    const p = job.progress;
    progress.value = job.state === "succeeded" ? 1 : p.fraction;
    progress.setAttribute("aria-valuenow", String(Math.round(progress.value * 100)));
    progress.setAttribute("aria-valuetext", `${Math.round(progress.value * 100)} %`);
    $("job-state").textContent = job.state;
    const remaining = p.estimated_remaining_s;
    $("job-text").textContent =
      `${Math.round(progress.value * 100)} % · ${p.events_done} of ~${p.events_expected} ${sustainedPanel ? "units of work" : "events"} · ${format(p.elapsed_s)} s elapsed` +
      (remaining !== null && remaining !== undefined && job.state === "running" ? ` · about ${format(remaining)} s remaining` : "");
    const done = ["succeeded", "failed", "cancelled", "interrupted"].includes(job.state);
    $("job-cancel").hidden = done;
    if (!shown) {
      box.scrollIntoView({ block: "nearest" });
      shown = true;
    }
    // The status line beside the form says what the job is doing (the bar beside it, how far).
    if (!done) status.textContent = `${what} is ${job.state === "queued" ? "queued" : "running"} as a job: ${Math.round(progress.value * 100)} % done…`;
    if (done) {
      if (job.state === "succeeded") {
        const { data, response } = await api.GET("/v1/jobs/{id}/result", { params: { path: { id } } });
        if (data !== undefined && response.ok) {
          status.textContent = "Job finished.";
          // JSON was asked for; today's type is `result | string` (JSON or CSV).
          if (sustained) showSustained(data as unknown as SustainedResult, body, id);
          else if (kind === "sustained-monte-carlo") showMonteCarlo(data as unknown as MonteCarloResult, id, body);
          else showStudy(data as unknown as StudyResult, kind);
          if (sustained && !body) {
            status.textContent =
              "Job finished. The link carried no request: the form shows the page's defaults, not this job's inputs (they are in the result's JSON and report).";
          }
        } else {
          status.textContent = `The job's result could not be read (${response.status}).`;
          staleAfterJob(kind, "The job's result could not be read.");
        }
      } else {
        status.textContent = job.error ? `Job ${job.state}: ${job.error.title}: ${job.error.detail}` : `Job ${job.state}.`;
        staleAfterJob(kind, `The job of the form's inputs ended ${job.state}.`);
      }
      return;
    }
    job = undefined;
    await new Promise((resolve) => setTimeout(resolve, 250));
  }
}

async function cancelJob(): Promise<void> {
  const id = current.jobId;
  if (!id) return;
  if (polling) polling.stop = true;
  const { data, response } = await api.DELETE("/v1/jobs/{id}", { params: { path: { id } } });
  $("job-state").textContent = data ? `${data.state} (deleted)` : `delete answered ${response.status}`;
  // (The estimate of the time remaining meant nothing once it was cancelled.)
  $("job-text").textContent = `${Math.round(($("job-progress") as HTMLProgressElement).value * 100)} % done when cancelled`;
  $("job-cancel").hidden = true;
  $(statusOf(current.jobKind)).textContent = "Job cancelled and deleted.";
  staleAfterJob(current.jobKind, "The job of the form's inputs was cancelled.");
}

/** A sustained run's or Monte Carlo study's job ended without a result: the one shown is older. */
function staleAfterJob(kind: StudyKind | undefined, why: string): void {
  if (kind === "sustained-slamming") markStale("sustained-result", why);
  else if (kind === "sustained-monte-carlo") markStale("monte-carlo-result", why);
}

/** The status line beside the form that starts a job of `kind`. */
function statusOf(kind: StudyKind | undefined): string {
  return kind === "sustained-slamming" ? "sustained-status" : kind === "sustained-monte-carlo" ? "monte-carlo-status" : "study-status";
}

const QUANTITIES: { key: keyof Schemas["SummaryTable"]; label: string; si?: keyof Schemas["SummaryTableSi"]; unit?: string; scale?: number }[] = [
  { key: "rebound_velocity", label: "Rebound velocity", si: "rebound_velocity_m_s", unit: "m/s" },
  { key: "max_skip_force", label: "Max skip force", si: "max_skip_force_n", unit: "kN", scale: 1e-3 },
  { key: "max_bunton_force", label: "Max bunton force", si: "max_bunton_force_n", unit: "kN", scale: 1e-3 },
  { key: "max_bending_moment", label: "Max bending moment", si: "max_bending_moment_n_m", unit: "kN·m", scale: 1e-3 },
  { key: "max_displacement", label: "Max displacement", si: "max_displacement_m", unit: "m" },
  { key: "contact_time", label: "Contact time", si: "contact_time_s", unit: "s" },
  { key: "rebound_position", label: "Rebound position", si: "rebound_position_m", unit: "m" },
  { key: "max_axial_tension", label: "Max axial tension", si: "max_axial_tension_n", unit: "kN", scale: 1e-3 },
];

/**
 * A table under its caption. The caption sits outside the table's scrolling box: inside, it
 * is as wide as the table, and at a phone's width it was cut off with the columns.
 */
function table(caption: string, head: string[], rows: (string | number)[][]): HTMLElement {
  const figure = document.createElement("figure");
  figure.className = "table-figure";
  const c = document.createElement("figcaption");
  c.textContent = caption;
  c.id = `table-caption-${++tableCount}`;
  const wrap = document.createElement("div");
  wrap.className = "table-wrap";
  const t = document.createElement("table");
  t.setAttribute("aria-labelledby", c.id);
  const thead = document.createElement("thead");
  const hr = document.createElement("tr");
  for (const h of head) hr.append(Object.assign(document.createElement("th"), { scope: "col", textContent: h }));
  thead.append(hr);
  const tbody = document.createElement("tbody");
  for (const row of rows) {
    const tr = document.createElement("tr");
    row.forEach((v, i) => {
      const el = document.createElement(i === 0 ? "th" : "td");
      if (i === 0) el.setAttribute("scope", "row");
      el.textContent = typeof v === "number" ? format(v) : v;
      tr.append(el);
    });
    tbody.append(tr);
  }
  t.append(thead, tbody);
  wrap.append(t);
  figure.append(c, wrap);
  return figure;
}
let tableCount = 0;

function showStudy(s: StudyResult, kind: StudyKind): void {
  current.study = s;
  $("study-result").hidden = false;
  $("study-id").textContent = s.id;
  $("study-engine").textContent = s.engine_version;
  $("engine-version").textContent = s.engine_version;
  $("study-events").textContent = String(s.events);
  const report = $("study-report") as HTMLAnchorElement;
  report.hidden = !current.studyJobId;
  if (current.studyJobId) report.href = `${BASE}/v1/jobs/${encodeURIComponent(current.studyJobId)}/report`;
  $("study-warnings").replaceChildren(...s.warnings.map((w) => Object.assign(document.createElement("li"), { textContent: w })));
  const controls = $("study-controls");
  controls.replaceChildren();
  const select = document.createElement("select");
  select.id = "study-quantity";
  const label = Object.assign(document.createElement("label"), { htmlFor: "study-quantity", textContent: "Quantity " });
  const draw = () => drawStudy(s, kind, select.value);
  if (kind === "impact-sweep") {
    for (const q of QUANTITIES) select.append(new Option(q.label, q.key));
    controls.append(label, select);
    select.addEventListener("change", draw);
  } else {
    const targets = (s as Schemas["WorstCaseResult"]).targets;
    for (const t of targets) select.append(new Option(t.replace(/_/g, " "), t));
    controls.append(Object.assign(label, { textContent: "Target " }), select);
    select.addEventListener("change", draw);
  }
  draw();
}

function drawStudy(s: StudyResult, kind: StudyKind, which: string): void {
  const parent = $("study-plots");
  const tables = $("study-tables");
  clearPlots(parent);
  tables.replaceChildren();
  const specs: PlotSpec[] = [];
  // Collected, then drawn together (each plot sized with every figure in the layout).
  const plot = (title: string, xLabel: string, yLabel: string, x: number[], series: Series[]) => specs.push({ title, xLabel, yLabel, x, series });
  if (kind === "impact-sweep") {
    const r = s as Schemas["ImpactSweepResult"];
    const q = QUANTITIES.find((x) => x.key === which) ?? QUANTITIES[0];
    const si = r.summary_si && q.si ? r.summary_si[q.si] : undefined;
    const scale = q.scale ?? 1;
    const value = (table: Schemas["SummaryTable"], tableSi: Schemas["SummaryTableSi"] | null | undefined, i: number) =>
      tableSi && q.si ? tableSi[q.si][i] * scale : table[q.key][i];
    const rowsOf = (p: number) => r.p.map((pv, i) => (pv === p ? i : -1)).filter((i) => i >= 0);
    const series: Series[] = [];
    for (const p of r.p_values) {
      const rows = rowsOf(p);
      series.push({ label: `p = ${format(p)}`, values: r.xi0_values.map((xi) => { const i = rows.find((j) => r.xi0[j] === xi); return i === undefined ? null : value(r.summary, r.summary_si, i); }) });
    }
    const cmp = r.comparison;
    if (cmp) {
      for (const [k, p] of r.p_values.entries()) {
        const rows = rowsOf(p);
        series.push({ label: `linear × ${format(cmp.model.continuity_factor)}, p = ${format(p)}`, dash: true, colour: k, values: r.xi0_values.map((xi) => { const i = rows.find((j) => r.xi0[j] === xi); return i === undefined ? null : value(cmp.summary, cmp.summary_si, i); }) });
      }
    }
    const unit = si ? q.unit ?? "" : "–";
    plot(`${q.label} against the impact position, one curve per p${cmp ? " (dashed: linear guide)" : ""}`, "ξ0 [spans]", unit, r.xi0_values, series);
    const ratioKey = q.key as keyof Schemas["RatioTable"];
    if (r.amplification && ratioKey in r.amplification) {
      const amp = r.amplification;
      tables.append(table(`Amplification of ${q.label.toLowerCase()} over p = 0`, ["ξ0", ...r.p_values.map((p) => `p = ${format(p)}`)],
        r.xi0_values.map((xi) => [format(xi), ...r.p_values.map((p) => { const i = rowsOf(p).find((j) => r.xi0[j] === xi); return i === undefined ? "–" : amp[ratioKey][i]; })])));
    }
    if (cmp && ratioKey in cmp.ratio) {
      tables.append(table(`Secondary stiffening over linear × ${format(cmp.model.continuity_factor)}: ${q.label.toLowerCase()}`, ["ξ0", ...r.p_values.map((p) => `p = ${format(p)}`)],
        r.xi0_values.map((xi) => [format(xi), ...r.p_values.map((p) => { const i = rowsOf(p).find((j) => r.xi0[j] === xi); return i === undefined ? "–" : cmp.ratio[ratioKey][i]; })])));
    }
    tables.append(table(`${q.label}${si ? ` [${q.unit}]` : " (dimensionless)"}`, ["ξ0", ...r.p_values.map((p) => `p = ${format(p)}`)],
      r.xi0_values.map((xi) => [format(xi), ...r.p_values.map((p) => { const i = rowsOf(p).find((j) => r.xi0[j] === xi); return i === undefined ? "–" : value(r.summary, r.summary_si, i); })])));
  } else if (kind === "worst-case") {
    const r = s as Schemas["WorstCaseResult"];
    const rows: (string | number)[][] = [];
    for (let i = 0; i < r.p.length; i++) {
      if (r.target[i] !== which) continue;
      rows.push([format(r.p[i]), r.xi0[i], r.value[i], r.value_si ? r.value_si[i] : "–", r.converged[i] ? "yes" : "no", r.amplification ? r.amplification[i] : "–", r.comparison ? r.comparison.ratio[i] : "–"]);
    }
    const x = r.p_values;
    const pick = (arr: number[]) => x.map((p) => { const i = r.p.findIndex((pv, j) => pv === p && r.target[j] === which); return i < 0 ? null : arr[i]; });
    const series: Series[] = [{ label: "worst ξ0", values: pick(r.xi0) }];
    plot(`Worst impact position for ${which.replace(/_/g, " ")} against p`, "p", "ξ0", x, series);
    const valueSeries: Series[] = [{ label: "secondary stiffening", values: pick(r.value) }];
    if (r.comparison) valueSeries.push({ label: `linear × ${format(r.comparison.model.continuity_factor)}`, dash: true, colour: 0, values: pick(r.comparison.value) });
    plot(`Worst ${which.replace(/_/g, " ")} (dimensionless) against p`, "p", "–", x, valueSeries);
    tables.append(table(`Worst case: ${which.replace(/_/g, " ")}`, ["p", "worst ξ0", "value", `value [${TARGET_UNITS[which as Schemas["Target"]] ?? "SI"}]`, "converged", "amplification", "over linear"], rows));
  } else {
    const r = s as Schemas["ParametricResult"];
    const x = r.parameter_values;
    const series: Series[] = r.p_values.map((p) => ({
      label: `p = ${format(p)}`,
      values: x.map((v) => { const i = r.p.findIndex((pv, j) => pv === p && r.parameter_value[j] === v && r.target[j] === which); return i < 0 ? null : r.value_si[i]; }),
    }));
    const unit = TARGET_UNITS[which as Schemas["Target"]] ?? "SI";
    plot(`Worst ${which.replace(/_/g, " ")} against ${r.parameter.replace(/_/g, " ")}, one curve per p`, r.parameter, unit, x, series);
    const rows: (string | number)[][] = [];
    for (let i = 0; i < r.p.length; i++) {
      if (r.target[i] !== which) continue;
      rows.push([format(r.parameter_value[i]), r.p[i], r.xi0[i], r.value_si[i], r.converged[i] ? "yes" : "no", r.amplification ? r.amplification[i] : "–", r.comparison ? r.comparison.ratio[i] : "–"]);
    }
    tables.append(table(`Parametric: ${which.replace(/_/g, " ")}`, [r.parameter, "p", "worst ξ0", `value [${unit}]`, "converged", "amplification", "over linear"], rows));
  }
  drawPlots(parent, specs);
}

// ---------------------------------------------------------------- start

async function engineVersion(): Promise<void> {
  const { data } = await api.GET("/healthz");
  if (data) $("engine-version").textContent = data.engine_version;
}

function init(): void {
  buildCaseForm();
  buildStudyForm();
  initSustained({
    async post(body) {
      // Read from the form (text where a number does not parse, for the server to judge): cast.
      const { data, error, response } = await api.POST("/v1/sustained-slamming", {
        body: body as Schemas["SustainedRequest"],
      });
      return { status: response.status, data: data ?? error, cache: response.headers.get("x-cache") ?? "" };
    },
    followJob: (id, first, body) => followJob(id, "sustained-slamming", first as JobStatus, body),
    async postMonteCarlo(body) {
      const { data, error, response } = await api.POST("/v1/studies/sustained-monte-carlo", {
        body: body as Schemas["MonteCarloRequest"],
      });
      return { status: response.status, data: data ?? error, cache: response.headers.get("x-cache") ?? "" };
    },
    followMonteCarlo: (id, first, body) => followJob(id, "sustained-monte-carlo", first as JobStatus, body),
    reportMonteCarloProblem(problem, code) {
      // The run's fields are the run form's: `/run/physical/span_m` is its `/physical/span_m`.
      const map = (p: string) => (p.startsWith("/run/") ? [p.slice(4)] : [p]);
      reportProblem(problem, { status: code, statusText: "" } as Response, $("sustained-forms"), $("monte-carlo-errors"), $("monte-carlo-status"), map);
    },
    fetchCsv,
    reportProblem(problem, code) {
      reportProblem(problem, { status: code, statusText: "" } as Response, $("sustained-form"), $("sustained-errors"), $("sustained-status"));
    },
    csv: (body, jobId) =>
      jobId
        ? fetchCsv(`/v1/jobs/${encodeURIComponent(jobId)}/result`)
        : fetchCsv("/v1/sustained-slamming", { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(body) }),
    save,
    link(body) {
      const url = new URL(location.href);
      url.hash = `sustained=${b64url(JSON.stringify(body))}`;
      return url.href;
    },
    monteCarloLink(body) {
      const url = new URL(location.href);
      url.hash = `monte-carlo=${b64url(JSON.stringify(body))}`;
      return url.href;
    },
    reportHref: (jobId, id) =>
      jobId ? `${BASE}/v1/jobs/${encodeURIComponent(jobId)}/report` : `${BASE}/v1/studies/${encodeURIComponent(id)}/report`,
    table,
  });
  watchSizes();
  const preset = $("preset") as HTMLSelectElement;
  preset.append(new Option("(choose a preset)", ""));
  for (const p of PRESETS) preset.append(Object.assign(new Option(p.label, p.id), { title: p.title }));
  preset.addEventListener("change", () => {
    const p = PRESETS.find((x) => x.id === preset.value);
    if (p) writeCase(structuredClone(p.case));
  });
  for (const r of document.querySelectorAll<HTMLInputElement>('input[name="mode"]')) r.addEventListener("change", () => setMode(mode()));
  for (const r of document.querySelectorAll<HTMLInputElement>('input[name="plot-x"], input[name="plot-units"]'))
    r.addEventListener("change", () => { if (current.result) renderHistories(current.result); });
  $("case-form").addEventListener("submit", (e) => {
    e.preventDefault();
    void runCase(readCase());
  });
  $("study-form").addEventListener("submit", (e) => {
    e.preventDefault();
    void runStudy();
  });
  $("copy-link").addEventListener("click", () => {
    const input = $("share-link") as HTMLInputElement;
    input.select();
    void navigator.clipboard?.writeText(input.value).catch(() => undefined);
  });
  $("download-json").addEventListener("click", () => { if (current.result) save(`shaftslam-${current.result.id}.json`, "application/json", JSON.stringify(current.result, null, 2)); });
  $("download-csv").addEventListener("click", () => void downloadResultCsv());
  $("study-json").addEventListener("click", () => { if (current.study) save(`shaftslam-study-${current.study.id}.json`, "application/json", JSON.stringify(current.study, null, 2)); });
  $("study-csv").addEventListener("click", () => void downloadStudyCsv());
  $("job-cancel").addEventListener("click", () => void cancelJob());
  window.addEventListener("hashchange", () => void openFromHash());
  preset.value = "datum";
  writeCase(structuredClone(PRESETS[0].case));
  void engineVersion();
  void openFromHash().finally(() => { window.shaftslam.ready = true; });
}

init();
