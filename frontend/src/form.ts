// The case form: fields built from a table, each named by the JSON pointer the API uses for
// it, so that a problem's `errors[].pointer` finds its field directly.

import type { CaseDoc } from "./presets";

export interface FieldDef {
  /** JSON pointer of the member in the request document, e.g. `/physical/span_m`. */
  pointer: string;
  label: string;
  unit?: string;
  help?: string;
  kind?: "number" | "select" | "terms" | "list" | "checkbox";
  options?: string[];
  /** A default the form starts with (blank: the server's default). */
  value?: string;
  /** A text area instead of a one-line field (a list of many numbers). */
  multiline?: boolean;
  /** What an empty field shows, e.g. the form of its text. */
  placeholder?: string;
}

/** The controls that carry a value at a JSON pointer. */
export type Control = HTMLInputElement | HTMLSelectElement | HTMLTextAreaElement;

/** A selector of the controls under an element that carry a value at a pointer. */
export const CONTROLS = "[data-pointer]:is(input, select, textarea)";

const PHYSICAL: FieldDef[] = [
  { pointer: "/physical/effective_mass_kg", label: "Effective mass m_e", unit: "kg" },
  { pointer: "/physical/span_m", label: "Span l (bunton spacing)", unit: "m" },
  { pointer: "/physical/youngs_modulus_pa", label: "Young's modulus E", unit: "Pa" },
  { pointer: "/physical/area_m2", label: "Guide section area A", unit: "m²" },
  { pointer: "/physical/midspan_stiffness_n_per_m", label: "Guide midspan stiffness k_g", unit: "N/m", help: "or the second moment below" },
  { pointer: "/physical/second_moment_m4", label: "Second moment I", unit: "m⁴", help: "instead of k_g" },
  { pointer: "/physical/continuity_factor", label: "Continuity factor", unit: "–", help: "multiplies k_g (default 1; SDRC used 1.9)" },
  { pointer: "/physical/bunton_stiffness_n_per_m", label: "Bunton stiffness k_b", unit: "N/m" },
  { pointer: "/physical/axial_spring_stiffness_n_per_m", label: "Axial spring stiffness k_a", unit: "N/m", help: "0 or blank: no axial springs" },
  { pointer: "/physical/axial_load_ratio", label: "Axial load ratio p", unit: "–", help: "−100 ≤ p < 1; or the axial force below" },
  { pointer: "/physical/axial_force_n", label: "Axial force", unit: "N", help: "instead of p" },
  { pointer: "/physical/hoisting_speed_m_s", label: "Hoisting speed v_s", unit: "m/s" },
  { pointer: "/physical/impact_velocity_m_s", label: "Impact velocity u_0", unit: "m/s" },
  { pointer: "/physical/impact_position", label: "Impact position ξ0", unit: "spans", help: "from the bunton below, 0 ≤ ξ0 < 1" },
  { pointer: "/physical/impact_height_m", label: "Impact height", unit: "m", help: "above the bunton below, instead of ξ0" },
];

/** The rigid skip, instead of the effective mass. */
const SKIP: FieldDef[] = [
  { pointer: "/physical/skip/mass_kg", label: "Skip mass", unit: "kg" },
  { pointer: "/physical/skip/inertia_kg_m2", label: "Skip moment of inertia", unit: "kg·m²" },
  { pointer: "/physical/skip/cg_to_corner_m", label: "Centre of gravity to corner", unit: "m" },
];

const DIMENSIONLESS: FieldDef[] = [
  { pointer: "/dimensionless/r", label: "r = k_b/k_g", unit: "–" },
  { pointer: "/dimensionless/k_bar", label: "k̄ = EA/(k_a l)", unit: "–", help: "blank: no axial springs" },
  { pointer: "/dimensionless/p", label: "p (axial compression ratio)", unit: "–", help: "−100 ≤ p < 1" },
  { pointer: "/dimensionless/v_bar", label: "V̄s (hoisting speed)", unit: "–" },
  { pointer: "/dimensionless/xi0", label: "ξ0 (impact position)", unit: "spans" },
  { pointer: "/dimensionless/y_dot0", label: "Ẏ0 (impact velocity)", unit: "–" },
];

const OPTIONS: FieldDef[] = [
  { pointer: "/guide_model", label: "Guide model", kind: "select", options: ["", "secondary_stiffening", "linear"] },
  { pointer: "/solver/fourier_terms", label: "Fourier terms N", kind: "terms", help: "1–1000 or “exact” (default 3)" },
  { pointer: "/solver/method", label: "Method", kind: "select", options: ["", "adaptive", "newmark"] },
  { pointer: "/solver/tolerance", label: "Tolerance (adaptive)", unit: "–", help: "default 6e-8" },
  { pointer: "/solver/time_step", label: "Time step Δτ (Newmark)", unit: "–", help: "default 0.01" },
  { pointer: "/solver/max_spans", label: "Max spans in contact", unit: "spans", help: "default 10, at most 100" },
  { pointer: "/history/points", label: "History points", unit: "points", help: "0: summary only (default 200)" },
  { pointer: "/history/sampling", label: "History sampling", kind: "select", options: ["", "uniform", "steps"] },
];

/** The id of the element of a pointer (`/physical/span_m` → `f-physical-span_m`). */
export function fieldId(prefix: string, pointer: string): string {
  return prefix + pointer.replace(/\//g, "-");
}

/** Builds the fields of `defs` into `parent`; `prefix` keeps ids of two forms apart. */
export function buildFields(parent: HTMLElement, defs: FieldDef[], prefix: string): void {
  for (const def of defs) {
    const id = fieldId(prefix, def.pointer);
    const row = document.createElement("div");
    row.className = "row";
    row.dataset.field = def.pointer;
    const label = document.createElement("label");
    label.htmlFor = id;
    label.textContent = def.label;
    if (def.unit) {
      const unit = document.createElement("span");
      unit.className = "unit";
      unit.textContent = ` [${def.unit}]`;
      label.append(unit);
    }
    let control: Control;
    if (def.multiline) {
      const area = document.createElement("textarea");
      area.rows = 3;
      area.autocomplete = "off";
      area.spellcheck = false;
      control = area;
    } else if (def.kind === "select") {
      const select = document.createElement("select");
      for (const o of def.options ?? []) {
        const opt = document.createElement("option");
        opt.value = o;
        opt.textContent = o === "" ? "(default)" : o;
        select.append(opt);
      }
      control = select;
    } else if (def.kind === "checkbox") {
      const input = document.createElement("input");
      input.type = "checkbox";
      control = input;
    } else {
      const input = document.createElement("input");
      input.type = "text";
      input.inputMode = def.kind === "terms" || def.kind === "list" ? "text" : "decimal";
      input.autocomplete = "off";
      input.spellcheck = false;
      control = input;
    }
    control.id = id;
    control.name = def.pointer;
    control.dataset.pointer = def.pointer;
    control.dataset.kind = def.kind ?? "number";
    if (def.placeholder && !(control instanceof HTMLSelectElement)) control.placeholder = def.placeholder;
    if (def.value !== undefined) {
      if (control instanceof HTMLInputElement && control.type === "checkbox") control.checked = def.value === "true";
      else control.value = def.value;
    }
    const describedBy: string[] = [];
    if (def.help) {
      const help = document.createElement("small");
      help.id = id + "-help";
      help.className = "help";
      help.textContent = def.help;
      describedBy.push(help.id);
      row.append(label, control, help);
    } else {
      row.append(label, control);
    }
    if (describedBy.length) control.setAttribute("aria-describedby", describedBy.join(" "));
    control.dataset.help = describedBy.join(" ");
    parent.append(row);
  }
}

export function buildCaseForm(): void {
  const physical = document.getElementById("physical-fields")!;
  buildFields(physical, PHYSICAL, "f");
  const skip = document.createElement("details");
  skip.className = "sub";
  const summary = document.createElement("summary");
  summary.textContent = "A rigid skip instead of the effective mass";
  const skipSet = document.createElement("fieldset");
  skipSet.dataset.pointer = "/physical/skip";
  const legend = document.createElement("legend");
  legend.className = "visually-hidden";
  legend.textContent = "Skip";
  skipSet.append(legend);
  buildFields(skipSet, SKIP, "f");
  skip.append(summary, skipSet);
  physical.append(skip);
  buildFields(document.getElementById("dimensionless-fields")!, DIMENSIONLESS, "f");
  buildFields(document.getElementById("option-fields")!, OPTIONS, "f");
}

/** Which kind of case the form holds. */
export function mode(): "physical" | "dimensionless" {
  const checked = document.querySelector<HTMLInputElement>('input[name="mode"]:checked');
  return checked?.value === "dimensionless" ? "dimensionless" : "physical";
}

export function setMode(m: "physical" | "dimensionless"): void {
  for (const r of document.querySelectorAll<HTMLInputElement>('input[name="mode"]')) r.checked = r.value === m;
  document.getElementById("physical-fields")!.hidden = m !== "physical";
  document.getElementById("dimensionless-fields")!.hidden = m !== "dimensionless";
}

/**
 * The value of a text field as the document carries it: a number when it reads as one, the
 * text itself otherwise, so that the server (not this page) judges it and its problem names
 * the field. Blank: left out (the server's default).
 */
export function parseValue(kind: string, raw: string): unknown {
  const v = raw.trim();
  if (v === "") return undefined;
  if (kind === "select") return v;
  if (kind === "terms" && v.toLowerCase() === "exact") return "exact";
  if (kind === "list") return v.split(/[\s,;]+/).filter((s) => s !== "").map((s) => (isNumber(s) ? Number(s) : s));
  return isNumber(v) ? Number(v) : v;
}

/**
 * The visible text fields under `root` whose text is not a number (a list: any of its
 * items), each as a problem at its field. The server stops at the first such field (a
 * document that does not parse has no further fields to judge), so the page finds all of
 * them itself and shows them together; ranges stay the server's to judge.
 */
export function nonNumbers(root: HTMLElement): FieldProblem[] {
  const found: FieldProblem[] = [];
  for (const el of root.querySelectorAll<HTMLInputElement | HTMLTextAreaElement>("input[data-pointer], textarea[data-pointer]")) {
    if (el.type === "checkbox" || el.closest("[hidden]")) continue;
    const kind = el.dataset.kind ?? "number";
    const value = parseValue(kind, el.value);
    const items = Array.isArray(value) ? value : [value];
    const text = items.find((v) => typeof v === "string" && !(kind === "terms" && v === "exact"));
    if (typeof text === "string") {
      const expected = kind === "terms" ? "a whole number or “exact”" : kind === "list" ? "numbers separated by commas, spaces or new lines" : "a number";
      found.push({ pointer: el.dataset.pointer!, message: `“${text}” is not a number`, allowed: expected, value: el.value });
    }
  }
  return found;
}

function isNumber(s: string): boolean {
  return /^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$/.test(s);
}

/** Sets `value` at `pointer` inside `doc`, creating objects on the way. */
export function setAt(doc: Record<string, unknown>, pointer: string, value: unknown): void {
  const parts = pointer.split("/").slice(1);
  let node: Record<string, unknown> = doc;
  for (const part of parts.slice(0, -1)) {
    const next = node[part];
    if (typeof next !== "object" || next === null) node[part] = {};
    node = node[part] as Record<string, unknown>;
  }
  node[parts[parts.length - 1]] = value;
}

export function getAt(doc: unknown, pointer: string): unknown {
  let node: unknown = doc;
  for (const part of pointer.split("/").slice(1)) {
    if (typeof node !== "object" || node === null) return undefined;
    node = (node as Record<string, unknown>)[part];
  }
  return node;
}

/** Reads the controls under `root` (those with a pointer) into a document. */
export function readControls(root: ParentNode, doc: Record<string, unknown> = {}): Record<string, unknown> {
  for (const el of root.querySelectorAll<Control>(CONTROLS)) {
    const kind = el.dataset.kind ?? "number";
    let value: unknown;
    if (el instanceof HTMLInputElement && el.type === "checkbox") value = el.checked ? true : undefined;
    else value = parseValue(kind, el.value);
    if (value !== undefined) setAt(doc, el.dataset.pointer!, value);
  }
  return doc;
}

/** The case the form describes. */
export function readCase(): CaseDoc {
  const m = mode();
  const doc: CaseDoc = {};
  readControls(document.getElementById(m === "physical" ? "physical-fields" : "dimensionless-fields")!, doc);
  if (doc[m] === undefined) doc[m] = {};
  readControls(document.getElementById("option-fields")!, doc);
  return doc;
}

/**
 * A value as a field shows it: numbers of more than seven digits, or smaller than 1e-4, in
 * exponent form ("2e11", not "200000000000", which a phone-width field cuts off); the field
 * reads either form back as the same number.
 */
export function fieldText(v: unknown): string {
  if (v === undefined || v === null) return "";
  if (typeof v === "number" && v !== 0 && Number.isFinite(v) && (Math.abs(v) >= 1e7 || Math.abs(v) < 1e-4)) {
    return v.toExponential().replace("e+", "e");
  }
  return String(v);
}

/** Fills the form with `doc` (every other field blank). */
export function writeCase(doc: CaseDoc): void {
  setMode(doc.dimensionless !== undefined && doc.dimensionless !== null ? "dimensionless" : "physical");
  for (const el of document.querySelectorAll<Control>(`#case-form ${CONTROLS}`)) {
    const v = getAt(doc, el.dataset.pointer!);
    el.value = fieldText(v);
  }
  const skip = getAt(doc, "/physical/skip");
  const details = document.querySelector<HTMLDetailsElement>("#physical-fields details");
  if (details) details.open = skip !== undefined && skip !== null;
  const options = document.getElementById("options") as HTMLDetailsElement;
  if (doc.solver !== undefined || doc.guide_model !== undefined || getAt(doc, "/history/sampling") !== undefined) options.open = true;
}

export interface FieldProblem {
  pointer: string;
  message: string;
  allowed?: string;
  value?: unknown;
}

/** Removes every field error under `root`. */
export function clearErrors(root: HTMLElement, box: HTMLElement): void {
  for (const el of root.querySelectorAll<HTMLElement>("[aria-invalid]")) {
    el.removeAttribute("aria-invalid");
    const help = el.dataset.help ?? "";
    if (help) el.setAttribute("aria-describedby", help);
    else el.removeAttribute("aria-describedby");
  }
  for (const el of root.querySelectorAll(".field-error")) el.remove();
  box.hidden = true;
  box.replaceChildren();
}

/**
 * Shows each problem at the field its pointer names (or the nearest enclosing one that the
 * form has, e.g. `/physical` for a missing member): `aria-invalid` on the control and its
 * message linked by `aria-describedby`. Problems no field can hold, and a list of all of them,
 * go to `box`. `map` turns an API pointer into the form's (studies strip `/base`).
 */
export function showErrors(
  root: HTMLElement,
  box: HTMLElement,
  title: string,
  problems: FieldProblem[],
  map: (pointer: string) => string[] = (p) => [p],
): void {
  clearErrors(root, box);
  const heading = document.createElement("p");
  heading.textContent = title;
  box.append(heading);
  const list = document.createElement("ul");
  let first: HTMLElement | null = null;
  let n = 0;
  for (const problem of problems) {
    const text = problem.message + (problem.allowed ? ` (allowed: ${problem.allowed})` : "");
    const target = findTarget(root, map(problem.pointer));
    const item = document.createElement("li");
    if (target) {
      const msg = document.createElement("span");
      msg.className = "field-error";
      msg.id = `err-${root.id}-${n++}`;
      msg.textContent = text;
      const control = target.matches("input, select, textarea") ? target : target.querySelector<HTMLElement>("input, select, textarea");
      const host = control ?? target;
      host.setAttribute("aria-invalid", "true");
      const described = [host.getAttribute("aria-describedby") ?? "", msg.id].filter((s) => s).join(" ");
      host.setAttribute("aria-describedby", described);
      if (target.matches("input, select, textarea")) target.closest(".row")?.append(msg);
      else target.append(msg);
      const link = document.createElement("a");
      link.href = "#" + host.id;
      link.textContent = `${labelOf(host) ?? problem.pointer}: ${text}`;
      link.addEventListener("click", (e) => {
        e.preventDefault();
        openAncestors(host);
        host.focus();
      });
      item.append(link);
      first ??= host;
    } else {
      item.textContent = `${problem.pointer || "(the document)"}: ${text}`;
    }
    list.append(item);
  }
  box.append(list);
  box.hidden = false;
  if (first) {
    openAncestors(first);
    first.focus();
  } else {
    box.focus();
  }
}

function findTarget(root: HTMLElement, pointers: string[]): HTMLElement | null {
  for (let pointer of pointers) {
    for (;;) {
      const el = root.querySelector<HTMLElement>(`[data-pointer="${CSS.escape(pointer)}"]`);
      if (el && !el.closest("[hidden]")) return el;
      if (pointer === "") break;
      pointer = pointer.slice(0, pointer.lastIndexOf("/"));
    }
  }
  return null;
}

function labelOf(el: HTMLElement): string | null {
  const label = el.id ? document.querySelector<HTMLLabelElement>(`label[for="${CSS.escape(el.id)}"]`) : null;
  return label?.firstChild?.textContent ?? null;
}

function openAncestors(el: HTMLElement): void {
  for (let d = el.closest("details"); d; d = d.parentElement?.closest("details") ?? null) d.open = true;
}
