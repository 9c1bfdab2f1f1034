// Drives the front-end in Debian's Chromium with playwright-core (no browser download: the
// system's /usr/bin/chromium). Started by tests/frontend_browser.rs against a real server on
// 127.0.0.1:<port>:
//   node frontend/tests/browser.mjs --base http://127.0.0.1:PORT --out target/frontend-browser
// Every step waits for a condition with a time limit (never a bare sleep); a failed step
// saves a screenshot (fail-<step>.png) in --out and the script exits 1. Requests to any host
// but the server are aborted and fail the run (the page must load nothing from elsewhere).
// Prints one `ok <step>` or `SKIP <step>: why` line per step and `figures: {...}` (JSON).

import { chromium } from "playwright-core";
import { mkdirSync, mkdtempSync, readFileSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const args = Object.fromEntries(
  process.argv.slice(2).reduce((acc, a, i, all) => (a.startsWith("--") ? [...acc, [a.slice(2), all[i + 1]]] : acc), []),
);
const base = args.base;
const out = args.out ?? "target/frontend-browser";
const executablePath = args.chromium ?? process.env.SHAFTSLAM_CHROMIUM ?? "/usr/bin/chromium";
if (!base) throw new Error("--base http://127.0.0.1:PORT is required");
mkdirSync(out, { recursive: true });
const repo = join(dirname(fileURLToPath(import.meta.url)), "..", "..");
const datum = JSON.parse(readFileSync(join(repo, "cases", "datum-shaft.json"), "utf8"));

const T = 20_000; // every wait's limit, ms
const figures = {};
const foreign = [];
const profile = mkdtempSync(join(tmpdir(), "shaftslam-chromium-"));
let context;
let page;
let failed = false;

/** Runs one step; on failure a screenshot of the page, and the run fails. */
async function step(name, fn) {
  try {
    const skipped = await fn();
    if (typeof skipped === "string") console.log(`SKIP ${name}: ${skipped}`);
    else console.log(`ok ${name}`);
  } catch (e) {
    failed = true;
    console.log(`FAILED ${name}: ${e?.stack ?? e}`);
    if (page) {
      await page.screenshot({ path: join(out, `fail-${name}.png`), fullPage: true }).catch(() => undefined);
      const said = await page
        .evaluate(() => ["run-status", "form-errors", "study-status", "study-errors", "job-text", "sustained-status", "sustained-errors", "monte-carlo-status", "monte-carlo-errors"].map((id) => `${id}: ${document.getElementById(id)?.textContent ?? ""}`).join("\n"))
        .catch(() => "");
      console.log(`the page said:\n${said}`);
    }
    throw e;
  }
}

function assert(cond, message) {
  if (!cond) throw new Error(message);
}

function close(a, b, rel) {
  return Math.abs(a - b) <= rel * Math.max(Math.abs(a), Math.abs(b), 1e-300);
}

/** The datum skip of sustained.md §6 (rigid skip, c = 10 mm) with axial load ratio `p` over
 * `spans` spans, and a misalignment when given: the request the page's preset makes. */
function datumSkip({ p, spans, misalignment }) {
  return {
    physical: {
      skip: { mass_kg: 20000, inertia_kg_m2: 2.5e5, top_plate_above_cg_m: 6.0, bottom_plate_below_cg_m: 6.0 },
      span_m: 6.1, youngs_modulus_pa: 2.0e11, area_m2: 7.213e-3,
      midspan_stiffness_n_per_m: 427000, bunton_stiffness_n_per_m: 2.633e7,
      axial_spring_stiffness_n_per_m: 4.9145e7, axial_load_ratio: p,
      hoisting_speed_m_s: 15.24, impact_velocity_m_s: 1.0, impact_position: 0.5,
      clearance_a_m: 0.01, clearance_b_m: 0.01,
    },
    model: "rigid_skip",
    spans,
    ...(misalignment ? { misalignment } : {}),
  };
}

async function api(path, body, accept = "application/json") {
  const res = await fetch(base + path, {
    method: body === undefined ? "GET" : "POST",
    headers: { "content-type": "application/json", accept },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  return { status: res.status, json: res.headers.get("content-type")?.includes("json") ? await res.json() : await res.text() };
}

/** Whether every canvas under `selector` has pixels of a series colour (the plots drew). */
async function plotsDrew(selector) {
  return page.evaluate((sel) => {
    const canvases = [...document.querySelectorAll(`${sel} canvas`)];
    return canvases.map((c) => {
      const ctx = c.getContext("2d");
      if (!ctx || c.width === 0 || c.height === 0) return 0;
      const d = ctx.getImageData(0, 0, c.width, c.height).data;
      let coloured = 0;
      for (let i = 0; i < d.length; i += 4) {
        const [r, g, b, a] = [d[i], d[i + 1], d[i + 2], d[i + 3]];
        // A saturated pixel: a series stroke (axes and grid are grey).
        if (a > 100 && Math.max(r, g, b) - Math.min(r, g, b) > 60) coloured++;
      }
      return coloured;
    });
  }, selector);
}

/** Pixels of the guide faces' grey (plot.ts' palette 6) drawn opaque on the canvases under `selector`. */
async function greyPixels(selector) {
  return page.evaluate((sel) => {
    let grey = 0;
    for (const c of document.querySelectorAll(`${sel} canvas`)) {
      const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
      for (let i = 0; i < d.length; i += 4) {
        if (d[i + 3] > 150 && Math.abs(d[i] - 0x7f) <= 20 && Math.abs(d[i + 1] - 0x8c) <= 20 && Math.abs(d[i + 2] - 0x8d) <= 20) grey++;
      }
    }
    return grey;
  }, selector);
}

/** The field-error messages `aria-describedby` links to the control `sel`. */
async function messagesAt(sel) {
  return page.evaluate((sel) => {
    const el = document.querySelector(sel);
    const ids = (el.getAttribute("aria-describedby") ?? "").split(/\s+/);
    const messages = ids.map((id) => document.getElementById(id)).filter((m) => m?.classList.contains("field-error"));
    return { messages: messages.map((m) => m.textContent), sameRow: messages.every((m) => m.closest(".row") === el.closest(".row")), focused: document.activeElement?.id };
  }, sel);
}

/** The stale-result note of `sel` (`#sustained-result`, `#monte-carlo-result`) when shown, else null. */
async function staleNote(sel) {
  return page.evaluate((sel) => {
    const note = document.querySelector(`${sel} > .stale-note`);
    return note && !note.hidden && !note.closest("[hidden]") && note.getBoundingClientRect().height > 0 ? note.textContent : null;
  }, sel);
}

try {
  context = await chromium.launchPersistentContext(profile, {
    executablePath,
    headless: true,
    // No connection anywhere but the server: the flags keep Chromium's own services quiet.
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync"],
    viewport: { width: 1280, height: 900 },
    acceptDownloads: true,
  });
  const host = new URL(base).host;
  await context.route("**/*", (route) => {
    const url = new URL(route.request().url());
    if (url.protocol === "blob:" || url.protocol === "data:" || url.host === host) return route.continue();
    foreign.push(url.href);
    return route.abort();
  });
  page = context.pages()[0] ?? (await context.newPage());
  const consoleErrors = [];
  page.on("pageerror", (e) => consoleErrors.push(String(e)));

  await step("first-load", async () => {
    const cdp = await context.newCDPSession(page);
    await cdp.send("Network.enable");
    await cdp.send("Network.setCacheDisabled", { cacheDisabled: true });
    let bytes = 0;
    const requests = [];
    cdp.on("Network.requestWillBeSent", (e) => requests.push(e.request.url));
    cdp.on("Network.loadingFinished", (e) => (bytes += e.encodedDataLength));
    await page.goto(base + "/", { waitUntil: "load" });
    await page.waitForFunction(() => window.shaftslam?.ready === true, null, { timeout: T });
    await page.waitForFunction(() => document.getElementById("engine-version").textContent !== "…", null, { timeout: T });
    await cdp.send("Network.setCacheDisabled", { cacheDisabled: false });
    await cdp.detach();
    figures.first_load_bytes = bytes;
    figures.first_load_requests = requests.length;
    assert(bytes <= 150 * 1024, `first load transferred ${bytes} bytes (> 150 KB)`);
    assert(requests.every((u) => u.startsWith(base)), `first load asked another host: ${requests.join(", ")}`);
  });

  let pageSummary;
  await step("datum-shaft-by-keyboard", async () => {
    await page.selectOption("#preset", "datum");
    // Tab from the preset to the run button, then Enter: the form works without a mouse.
    await page.focus("#preset");
    for (let i = 0; i < 80; i++) {
      if (await page.evaluate(() => document.activeElement?.id === "run")) break;
      await page.keyboard.press("Tab");
    }
    assert(await page.evaluate(() => document.activeElement?.id === "run"), "Tab never reached the run button");
    await page.keyboard.press("Enter");
    await page.waitForFunction(() => !document.getElementById("result").hidden && document.querySelector("#summary tbody tr"), null, { timeout: T });
    pageSummary = await page.evaluate(() => {
      const read = (prefix) => Object.fromEntries([...document.querySelectorAll(`[data-testid^="${prefix}"]`)].map((el) => [el.dataset.testid.slice(prefix.length), el.textContent]));
      return { id: document.getElementById("result-id").textContent, si: read("si-"), nd: read("nd-") };
    });
  });

  await step("summary-matches-api", async () => {
    const { status, json } = await api("/v1/simulations", datum);
    assert(status === 200, `API answered ${status}`);
    assert(pageSummary.id === json.id, `page shows id ${pageSummary.id}, the API ${json.id}`);
    const scale = { max_skip_force: 1e-3, max_bunton_force: 1e-3, max_bending_moment: 1e-3, max_axial_tension: 1e-3 };
    const siKey = { rebound_position: "rebound_position_m", contact_time: "contact_time_s", rebound_velocity: "rebound_velocity_m_s", max_displacement: "max_displacement_m", max_skip_force: "max_skip_force_n", max_bunton_force: "max_bunton_force_n", max_bending_moment: "max_bending_moment_n_m", max_axial_tension: "max_axial_tension_n" };
    let n = 0;
    for (const [key, text] of Object.entries(pageSummary.nd)) {
      // Six significant digits on the page: within 5e-6 relative of the API's number.
      assert(close(parseFloat(text), json.summary[key], 6e-6), `${key}: page ${text}, API ${json.summary[key]}`);
      n++;
    }
    for (const [key, text] of Object.entries(pageSummary.si)) {
      const want = json.summary_si[siKey[key]] * (scale[key] ?? 1);
      assert(close(parseFloat(text), want, 6e-6), `${key} (SI): page ${text}, API ${want}`);
      n++;
    }
    assert(n >= 16, `only ${n} summary numbers on the page`);
    figures.summary_numbers_compared = n;
  });

  await step("plots-drew", async () => {
    await page.waitForFunction(() => document.querySelectorAll("#plots canvas").length >= 5 && document.querySelectorAll("#fd-plot canvas").length >= 1, null, { timeout: T });
    const histories = await plotsDrew("#plots");
    assert(histories.length >= 5 && histories.every((n) => n > 50), `history plots: coloured pixels ${histories}`);
    const fd = await plotsDrew("#fd-plot");
    assert(fd.length >= 1 && fd.every((n) => n > 50), `force–deflection plot: coloured pixels ${fd}`);
    // Against time as well.
    await page.check('input[name="plot-x"][value="time"]');
    await page.waitForFunction(() => document.querySelector("#plots .u-legend th")?.textContent?.includes("time"), null, { timeout: T });
    const again = await plotsDrew("#plots");
    assert(again.every((n) => n > 50), `history plots against time: ${again}`);
    await page.check('input[name="plot-x"][value="position"]');
  });

  await step("downloads", async () => {
    for (const [button, check] of [
      ["#download-json", (text) => JSON.parse(text).id === pageSummary.id],
      ["#download-csv", (text) => text.split("\n")[0].includes("skip_force") && text.split("\n").length > 100],
    ]) {
      const [download] = await Promise.all([page.waitForEvent("download", { timeout: T }), page.click(button)]);
      const text = readFileSync(await download.path(), "utf8");
      assert(check(text), `${button} saved ${download.suggestedFilename()}: ${text.slice(0, 120)}`);
    }
  });

  await step("screenshots", async () => {
    await page.screenshot({ path: join(out, "desktop.png"), fullPage: false });
    await page.setViewportSize({ width: 390, height: 844 });
    await page.waitForFunction(() => document.documentElement.scrollWidth <= 400, null, { timeout: T }).catch(() => undefined);
    const overflow = await page.evaluate(() => document.documentElement.scrollWidth);
    await page.screenshot({ path: join(out, "phone.png"), fullPage: true });
    assert(overflow <= 392, `at 390 px the page is ${overflow} px wide (scrolls sideways)`);
    await page.setViewportSize({ width: 1280, height: 900 });
  });

  await step("report-link", async () => {
    const href = await page.getAttribute("#report-link", "href");
    assert(href && href.includes(`/v1/simulations/${pageSummary.id}/report`), `report link ${href}`);
    const res = await fetch(new URL(href, base));
    assert(res.status === 200 && res.headers.get("content-type")?.startsWith("text/html"), `report answered ${res.status} ${res.headers.get("content-type")}`);
    const html = await res.text();
    assert(html.includes(pageSummary.id) && (html.match(/<svg/g) || []).length >= 10, "the report names the result and has its plots");
    await page.click("#report-link");
    await page.waitForURL(/\/report$/, { timeout: T });
    await page.goBack();
    await page.waitForFunction(() => window.shaftslam?.ready === true && !document.getElementById("result").hidden, null, { timeout: T });
  });

  await step("shared-link-reopens", async () => {
    const link = await page.inputValue("#share-link");
    const other = await context.newPage();
    try {
      await other.goto(link);
      await other.waitForFunction((id) => document.getElementById("result-id")?.textContent === id, pageSummary.id, { timeout: T });
      // An evicted (here: never stored) id is recomputed from the case the link carries.
      const evicted = link.replace(/result=[^&]+/, `result=${"0".repeat(32)}`);
      await other.goto("about:blank");
      await other.goto(evicted);
      await other.waitForFunction((id) => document.getElementById("result-id")?.textContent === id, pageSummary.id, { timeout: T });
    } finally {
      await other.close();
    }
  });

  await step("field-error-at-the-field", async () => {
    // A value out of range: the service's problem names /physical/axial_load_ratio.
    await page.fill("#f-physical-axial_load_ratio", "1.5");
    await page.click("#run");
    const field = "#f-physical-axial_load_ratio";
    await page.waitForSelector(`${field}[aria-invalid="true"]`, { timeout: T });
    const info = await messagesAt(field);
    assert(info.messages.length === 1 && info.sameRow && info.focused === "f-physical-axial_load_ratio", `message at the field: ${JSON.stringify(info)}`);
    const p = await api("/v1/simulations", { ...datum, physical: { ...datum.physical, axial_load_ratio: 1.5 } });
    assert(p.status === 422 && p.json.errors.some((e) => e.pointer === "/physical/axial_load_ratio"), `API: ${JSON.stringify(p.json)}`);
    const apiMessage = p.json.errors.find((e) => e.pointer === "/physical/axial_load_ratio").message;
    assert(info.messages[0].includes(apiMessage), `field shows "${info.messages[0]}", the API says "${apiMessage}"`);
    figures.field_error = info.messages[0];
    // A type error (text where a number belongs) at its own field; the earlier one is gone.
    await page.fill("#f-physical-axial_load_ratio", "0.5");
    await page.fill("#f-physical-span_m", "six");
    await page.click("#run");
    await page.waitForSelector(`#f-physical-span_m[aria-invalid="true"]`, { timeout: T });
    const span = await messagesAt("#f-physical-span_m");
    assert(span.messages.length === 1 && span.sameRow, `type error at the field: ${JSON.stringify(span)}`);
    assert((await page.getAttribute(field, "aria-invalid")) === null, "the corrected field is no longer invalid");
    await page.selectOption("#preset", "datum");
  });

  await step("impact-sweep", async () => {
    await page.selectOption("#preset", "table-3-1");
    await page.selectOption("#preset", "datum");
    await page.selectOption("#study-kind", "impact-sweep");
    await page.uncheck("#s-async");
    await page.click("#run-study");
    await page.waitForFunction(() => !document.getElementById("study-result").hidden && document.querySelectorAll("#study-plots canvas").length >= 1, null, { timeout: T });
    const drew = await plotsDrew("#study-plots");
    assert(drew.every((n) => n > 50), `sweep plot: ${drew}`);
    const curves = await page.evaluate(() => document.querySelectorAll("#study-plots .u-legend .u-series").length - 1);
    assert(curves >= 8, `sweep plot has ${curves} curves (4 p and their linear comparison)`);
    const tables = await page.locator("#study-tables table").count();
    assert(tables >= 3, `sweep tables: ${tables}`);
    // The page's address now reopens the study.
    const link = page.url();
    const id = await page.textContent("#study-id");
    assert(link.includes("#study=impact-sweep"), `study link ${link}`);
    const other = await context.newPage();
    try {
      await other.goto(link);
      await other.waitForFunction((id) => document.getElementById("study-id")?.textContent === id, id, { timeout: T });
    } finally {
      await other.close();
    }
  });

  await step("job-progress-to-100", async () => {
    await page.selectOption("#study-kind", "parametric");
    // Large enough to be seen running here (~1 s), small enough for a loaded CI machine; a
    // start of its own, so that no earlier run's result is in the cache (answered at once).
    await page.fill("#s-values-start", String(3000 + (Date.now() % 997)));
    await page.fill("#s-values-points", "30");
    await page.fill("#s-search-scan_points", "40");
    await page.check("#s-async");
    await page.click("#run-study");
    await page.waitForSelector("#job:not([hidden])", { timeout: T });
    const seen = new Set();
    const until = Date.now() + 120_000;
    for (;;) {
      const now = await page.evaluate(() => ({ v: document.getElementById("job-progress").getAttribute("aria-valuenow"), state: document.getElementById("job-state").textContent }));
      seen.add(now.v);
      if (now.v === "100" && now.state === "succeeded") break;
      assert(!["failed", "cancelled", "interrupted"].includes(now.state), `job ended ${now.state}`);
      assert(Date.now() < until, `progress stayed at ${now.v} (${now.state})`);
      await page.waitForFunction((v) => document.getElementById("job-progress").getAttribute("aria-valuenow") !== v || document.getElementById("job-state").textContent === "succeeded", now.v, { timeout: T, polling: "raf" }).catch(() => undefined);
    }
    // The job's result replaces the sweep's: its report link appears (a job's report).
    await page.waitForSelector("#study-report:not([hidden])", { timeout: T });
    await page.waitForFunction(() => document.querySelectorAll("#study-plots canvas").length >= 1, null, { timeout: T });
    figures.job_progress_values_seen = [...seen];
  });

  await step("job-report-link", async () => {
    const href = await page.getAttribute("#study-report", "href");
    const id = await page.textContent("#job-id");
    assert(href.endsWith(`/v1/jobs/${id}/report`), `job report link ${href}`);
    const res = await fetch(new URL(href, base));
    assert(res.status === 200 && res.headers.get("content-type")?.startsWith("text/html"), `job report answered ${res.status}`);
  });

  await step("job-cancel", async () => {
    // A large job (a fine scan at many points), cancelled from the page while it runs.
    await page.fill("#s-values-points", "60");
    await page.fill("#s-search-scan_points", "400");
    await page.check("#s-async");
    await page.click("#run-study");
    await page.waitForSelector("#job-cancel:not([hidden])", { timeout: T });
    await page.click("#job-cancel");
    await page.waitForFunction(() => document.getElementById("job-state").textContent.includes("deleted"), null, { timeout: T });
    const id = await page.textContent("#job-id");
    const res = await fetch(`${base}/v1/jobs/${id}`);
    assert(res.status === 410, `a deleted job answers ${res.status}`);
    // (No estimate of the time remaining is left beside a cancelled job.)
    const text = await page.textContent("#job-text");
    assert(text.includes("when cancelled") && !text.includes("remaining"), `job text: ${text}`);
    await page.fill("#s-search-scan_points", "");
  });

  await step("ten-thousand-points", async () => {
    await page.selectOption("#preset", "table-3-1");
    await page.selectOption("#preset", "datum");
    if (!(await page.evaluate(() => document.getElementById("options").open))) await page.click("#options > summary");
    await page.fill("#f-history-points", "10000");
    const runs = [];
    for (let i = 0; i < 3; i++) {
      // A different case each time (ξ0), so each answer is computed and plotted anew.
      await page.fill("#f-physical-impact_position", String(0.4 + i * 0.05));
      await page.evaluate(() => { window.shaftslam.timings = undefined; });
      await page.click("#run");
      await page.waitForFunction(() => window.shaftslam.timings?.points === 10000, null, { timeout: T });
      runs.push(await page.evaluate(() => window.shaftslam.timings));
    }
    // Interactive: the cursor reads values out, a drag zooms.
    const box = await page.locator("#plots .u-over").first().boundingBox();
    await page.mouse.move(box.x + box.width * 0.5, box.y + box.height * 0.5);
    const readout = await page.evaluate(() => document.querySelector("#plots .u-legend .u-series:nth-child(2) .u-value")?.textContent);
    assert(readout && readout !== "–" && readout !== "--", `cursor read-out: ${readout}`);
    const before = await page.evaluate(() => document.querySelector("#plots .u-legend .u-series .u-value")?.textContent);
    const range = () => page.evaluate(() => { const f = document.querySelector("#plots figure"); return [Number(f.dataset.xMin), Number(f.dataset.xMax)]; });
    const [min0, max0] = await range();
    await page.mouse.down();
    await page.mouse.move(box.x + box.width * 0.7, box.y + box.height * 0.5, { steps: 5 });
    await page.mouse.up();
    await page.waitForFunction((max0) => Number(document.querySelector("#plots figure").dataset.xMax) < max0, max0, { timeout: T });
    const [min1, max1] = await range();
    assert(min1 > min0 && max1 < max0, `the drag zoomed the x range [${min0}, ${max0}] to [${min1}, ${max1}]`);
    figures.zoomed = [min1, max1];
    figures.ten_thousand_points = runs;
    figures.cursor_readout = readout;
    figures.cursor_x = before;
    const worst = Math.max(...runs.map((r) => r.plotMs));
    figures.ten_thousand_points_worst_ms = worst;
    // The goal is 100 ms (BENCHMARKS.md); the assertion leaves room for a loaded CI machine.
    assert(worst < 1000, `10 000 points plotted ${worst} ms after the answer`);
  });

  await step("sustained-datum-skip", async () => {
    // The datum skip of sustained.md §6 over a few spans, run from its preset by keyboard.
    await page.selectOption("#sustained-preset", "datum-skip");
    await page.fill("#u-spans", "4");
    await page.uncheck("#u-async");
    await page.focus("#run-sustained");
    await page.keyboard.press("Enter");
    await page.waitForFunction(() => !document.getElementById("sustained-result").hidden && document.querySelector('[data-testid="sus-contacts"]'), null, { timeout: T });
    const shown = await page.evaluate(() => {
      const at = (key) => document.querySelector(`[data-testid="sus-${key}"]`);
      return {
        id: document.getElementById("sustained-id").textContent,
        contacts: at("contacts").textContent,
        force: Number(at("max_bunton_force_n").dataset.value),
        forceText: at("max_bunton_force_n").textContent,
        regime: at("classification").textContent,
        rows: document.querySelectorAll("#sustained-contacts tbody tr").length,
      };
    });
    const request = datumSkip({ p: 0.0, spans: 4 });
    const { status, json } = await api("/v1/sustained-slamming", request);
    assert(status === 200, `API answered ${status}: ${JSON.stringify(json).slice(0, 300)}`);
    assert(shown.id === json.id, `page shows id ${shown.id}, the API ${json.id}`);
    const n = json.contacts.guide.length;
    assert(n >= 4 && shown.contacts === String(n) && json.summary.contacts === n, `contacts: page ${shown.contacts}, API ${n}`);
    assert(shown.force === json.summary.max_bunton_force_n, `largest bunton force: page ${shown.force}, API ${json.summary.max_bunton_force_n}`);
    assert(close(parseFloat(shown.forceText), json.summary.max_bunton_force_n / 1e3, 6e-6), `largest bunton force shown "${shown.forceText}", API ${json.summary.max_bunton_force_n} N`);
    assert(shown.regime === json.regime.classification, `regime: page ${shown.regime}, API ${json.regime.classification}`);
    assert(shown.rows === Math.min(n, 20), `contact table rows ${shown.rows} of ${n}`);
    // A run answered at once has its printable report too (the cached result's).
    const reportHref = await page.getAttribute("#sustained-report", "href");
    assert(!(await page.isHidden("#sustained-report")) && reportHref.endsWith(`/v1/studies/${json.id}/report`), `report link ${reportHref}`);
    const reportAnswer = await fetch(new URL(reportHref, base));
    assert(reportAnswer.status === 200, `report of the run: ${reportAnswer.status}`);
    // Text in a number field: said at that field by the page, with every other such field.
    await page.fill("#u-physical-skip-mass_kg", "abc");
    await page.fill("#u-physical-span_m", "6,1x");
    await page.click("#run-sustained");
    await page.waitForSelector('#u-physical-span_m[aria-invalid="true"]', { timeout: T });
    assert((await page.getAttribute("#u-physical-skip-mass_kg", "aria-invalid")) === "true", "both non-numbers are marked");
    assert((await page.textContent("#sustained-errors")).includes("“abc” is not a number"), "the message names the text");
    await page.fill("#u-physical-skip-mass_kg", "20000");
    await page.fill("#u-physical-span_m", "6.1");
    figures.sustained = { contacts: n, max_bunton_force_n: shown.force, regime: shown.regime };
    // Every plot drew: the paths (contacts marked), two envelopes, the return map and the energy.
    await page.waitForFunction(() => document.querySelectorAll("#sustained-paths canvas").length >= 1 && document.querySelectorAll("#sustained-envelopes canvas").length >= 2 && document.querySelectorAll("#sustained-regime canvas").length >= 2, null, { timeout: T });
    for (const sel of ["#sustained-paths", "#sustained-envelopes", "#sustained-regime"]) {
      const drew = await plotsDrew(sel);
      assert(drew.every((k) => k > 50), `${sel}: coloured pixels ${drew}`);
    }
    const legend = await page.evaluate(() => [...document.querySelectorAll("#sustained-paths .u-legend .u-series .u-label")].map((l) => l.textContent));
    assert(["top plate", "bottom plate", "guide A face", "guide B face", "contacts on A"].every((l) => legend.includes(l)), `paths legend: ${legend}`);
    // The free play: y fixed around the faces at ±10 mm (far inside the paths' ±250 mm), the
    // faces drawn across it, the first spans shown; and back to the whole paths.
    await page.check('input[name="sustained-paths-view"][value="free-play"]');
    await page.waitForFunction(() => document.getElementById("sustained-paths").dataset.view === "free-play", null, { timeout: T });
    const free = await page.evaluate(() => ({ ...document.querySelector("#sustained-paths figure").dataset }));
    assert(Number(free.yMin) < -10 && Number(free.yMin) > -20 && Number(free.yMax) > 10 && Number(free.yMax) < 20, `free-play y range ${free.yMin} to ${free.yMax} mm`);
    assert(Number(free.xMin) === 0 && Number(free.xMax) <= 5 * 6.1 + 1e-9, `free-play x range ${free.xMin} to ${free.xMax} m`);
    const faces = await greyPixels("#sustained-paths");
    assert(faces > 200, `the guide faces drew ${faces} grey pixels in the free-play view`);
    await page.check('input[name="sustained-paths-view"][value="whole"]');
    await page.waitForFunction(() => document.getElementById("sustained-paths").dataset.view === "whole", null, { timeout: T });
    const whole = await page.evaluate(() => ({ ...document.querySelector("#sustained-paths figure").dataset }));
    assert(Number(whole.yMax) > 20, `the whole paths reach ${whole.yMax} mm`);
    await page.locator("#sustained").screenshot({ path: join(out, "sustained-desktop.png") });
    await page.setViewportSize({ width: 390, height: 844 });
    await page.waitForFunction(() => document.documentElement.scrollWidth <= 400, null, { timeout: T }).catch(() => undefined);
    const overflow = await page.evaluate(() => document.documentElement.scrollWidth);
    await page.locator("#sustained").screenshot({ path: join(out, "sustained-phone.png") });
    await page.setViewportSize({ width: 1280, height: 900 });
    assert(overflow <= 392, `at 390 px the page is ${overflow} px wide with the sustained result`);
  });

  await step("sustained-downloads-and-link", async () => {
    const id = await page.textContent("#sustained-id");
    for (const [button, check] of [
      ["#sustained-json", (text) => JSON.parse(text).id === id],
      ["#sustained-csv", (text) => text.split("\n").find((l) => !l.startsWith("#"))?.startsWith("guide,plate,start_height_m")],
    ]) {
      const [download] = await Promise.all([page.waitForEvent("download", { timeout: T }), page.click(button)]);
      const text = readFileSync(await download.path(), "utf8");
      assert(check(text), `${button} saved ${download.suggestedFilename()}: ${text.slice(0, 120)}`);
    }
    const link = await page.inputValue("#sustained-link");
    assert(link.includes("#sustained="), `sustained link ${link}`);
    const other = await context.newPage();
    try {
      await other.goto(link);
      await other.waitForFunction((id) => document.getElementById("sustained-id")?.textContent === id, id, { timeout: T });
    } finally {
      await other.close();
    }
  });

  await step("sustained-field-error-and-job", async () => {
    // A run of 5 spans, its result the form's (the result comes into view when it arrives).
    await page.fill("#u-spans", "5");
    const before = await page.textContent("#sustained-id");
    await page.click("#run-sustained");
    await page.waitForFunction((before) => document.getElementById("sustained-id").textContent !== before, before, { timeout: T });
    assert((await staleNote("#sustained-result")) === null, "a fresh result is marked stale");
    await page.waitForFunction(() => { const r = document.getElementById("sustained-result").getBoundingClientRect(); return r.top >= 0 && r.top < innerHeight; }, null, { timeout: T });
    // A clearance out of range: the service's problem names /physical/clearance_a_m.
    await page.fill("#u-physical-clearance_a_m", "-0.01");
    await page.click("#run-sustained");
    await page.waitForSelector('#u-physical-clearance_a_m[aria-invalid="true"]', { timeout: T });
    const info = await messagesAt("#u-physical-clearance_a_m");
    assert(info.messages.length === 1 && info.sameRow && info.focused === "u-physical-clearance_a_m", `message at the field: ${JSON.stringify(info)}`);
    // The 5 spans' result still shown is said to be the previous inputs', not the form's.
    const stale = await staleNote("#sustained-result");
    assert(stale?.includes("previous"), `the refused run left the previous result unmarked: ${stale}`);
    // As a job: the progress bar under the sustained form, in view, then its result and report link.
    await page.fill("#u-physical-clearance_a_m", "0.01");
    await page.fill("#u-spans", String(3 + (Date.now() % 997) / 1000));
    await page.check("#u-async");
    await page.click("#run-sustained");
    await page.waitForSelector("#sustained-form + #job:not([hidden])", { timeout: T });
    // (The report link is shown for a run answered at once too: wait for the job's end.)
    await page.waitForFunction(() => ["succeeded", "failed", "cancelled"].includes(document.getElementById("job-state")?.textContent ?? ""), null, { timeout: 60_000 });
    const state = await page.textContent("#job-state");
    assert(state === "succeeded", `sustained job ${state}`);
    await page.waitForFunction(() => !document.querySelector("#sustained-result.stale"), null, { timeout: T });
    assert((await staleNote("#sustained-result")) === null, "the job's result is still marked stale");
    await page.waitForFunction(() => document.getElementById("sustained-report")?.getAttribute("href")?.includes("/v1/jobs/"), null, { timeout: T });
    const report = await fetch(new URL(await page.getAttribute("#sustained-report", "href"), base));
    assert(report.status === 200 && (await report.text()).includes("Sustained slamming report"), `sustained report ${report.status}`);
    // The job's link carries its request: opened elsewhere it restores the form and the share link.
    const jobLink = page.url();
    assert(jobLink.includes("#job=") && jobLink.includes("&body="), `job link ${jobLink}`);
    const spans = await page.inputValue("#u-spans");
    const other = await context.newPage();
    try {
      await other.goto(jobLink);
      await other.waitForFunction(() => document.getElementById("job-state")?.textContent === "succeeded" && !document.getElementById("sustained-result").hidden, null, { timeout: 60_000 });
      assert((await other.inputValue("#u-spans")) === spans, `the job link restored spans ${await other.inputValue("#u-spans")}, not ${spans}`);
      assert((await other.inputValue("#sustained-link")).includes("#sustained="), "the share link of a job opened from its link");
    } finally {
      await other.close();
    }
    await page.uncheck("#u-async");
  });

  await step("sustained-convergence-check", async () => {
    // The run checked against itself at a tenth of the tolerance: the page's request is the
    // API's, and the summary says what the check found.
    await page.selectOption("#sustained-preset", "datum-skip");
    await page.fill("#u-spans", "3");
    await page.check("#u-convergence_check");
    // Each checkbox of the run form has its label beside it (on its line), at both widths.
    for (const width of [1280, 390]) {
      await page.setViewportSize({ width, height: width === 390 ? 844 : 900 });
      const boxes = await page.evaluate(() => ["u-async", "u-convergence_check"].map((id) => {
        const box = document.getElementById(id).getBoundingClientRect();
        const label = document.querySelector(`label[for="${id}"]`).getBoundingClientRect();
        return { id, beside: label.left >= box.right && label.top < box.bottom && label.bottom > box.top };
      }));
      assert(boxes.every((b) => b.beside), `at ${width} px a checkbox's label is not beside it: ${JSON.stringify(boxes)}`);
    }
    await page.setViewportSize({ width: 1280, height: 900 });
    const before = await page.textContent("#sustained-id");
    await page.click("#run-sustained");
    await page.waitForFunction((before) => document.getElementById("sustained-id").textContent !== before, before, { timeout: T });
    const { status, json } = await api("/v1/sustained-slamming", { ...datumSkip({ p: 0.0, spans: 3 }), convergence_check: true });
    assert(status === 200, `API answered ${status}`);
    assert((await page.textContent("#sustained-id")) === json.id, "the page's checked run is the API's");
    const verdict = await page.textContent('[data-testid="sus-convergence"]');
    assert(verdict === json.convergence_check.verdict && verdict.startsWith("Converged"), `verdict: ${verdict}`);
    await page.uncheck("#u-convergence_check");
  });

  await step("monte-carlo-form", async () => {
    // The run form's run over many seeds: the page's study is the API's (the same id), shown
    // in the sustained panel when its job ends, with its distribution and report.
    await page.selectOption("#sustained-preset", "datum-skip");
    await page.fill("#u-spans", "2");
    await page.fill("#mc-seeds", "6");
    await page.fill("#mc-rms_m", "0.002");
    await page.click("#run-monte-carlo");
    // While its job runs (at 1280 px), its progress and cancel button are under the form, in
    // view, and the form's status line says that the study runs and how far it is.
    await page.waitForFunction(() => {
      const box = document.querySelector("#monte-carlo-form + #job");
      if (!box || box.hidden || !["queued", "running"].includes(document.getElementById("job-state").textContent)) return false;
      const status = document.getElementById("monte-carlo-status").textContent;
      const inside = (el) => { const r = el.getBoundingClientRect(); return r.height > 0 && r.top >= 0 && r.bottom <= innerHeight; };
      return inside(box) && inside(document.getElementById("job-cancel")) && /Monte Carlo study is (running|queued) as a job: \d+ %/.test(status);
    }, null, { timeout: 60_000, polling: "raf" }).catch(async (e) => {
      const said = await page.evaluate(() => ({ status: document.getElementById("monte-carlo-status").textContent, job: document.getElementById("job").getBoundingClientRect().top, after: document.getElementById("job").previousElementSibling?.id }));
      throw new Error(`the running study's progress was not in view beside its form: ${JSON.stringify(said)} (${e.message.split("\n")[0]})`);
    });
    await page.waitForFunction(() => !document.getElementById("monte-carlo-result").hidden && document.querySelector("#monte-carlo-tables table"), null, { timeout: 60_000 });
    // Its result, at the top of the results column, is brought into view.
    await page.waitForFunction(() => { const r = document.getElementById("monte-carlo-result").getBoundingClientRect(); return r.top >= 0 && r.top < innerHeight; }, null, { timeout: T })
      .catch(async () => { throw new Error(`the study's result is not in view: its top at ${await page.evaluate(() => document.getElementById("monte-carlo-result").getBoundingClientRect().top)} px`); });
    const { status, json } = await api("/v1/studies/sustained-monte-carlo", { run: datumSkip({ p: 0.0, spans: 2 }), seeds: 6, rms_m: 0.002 });
    assert(status === 200, `API answered ${status}`);
    const shown = await page.evaluate(() => ({
      id: document.getElementById("monte-carlo-id").textContent,
      runs: document.getElementById("monte-carlo-runs").textContent,
      growing: document.querySelector('[data-testid="mc-growing"]').textContent,
      report: document.getElementById("monte-carlo-report").getAttribute("href"),
      canvases: document.querySelectorAll("#monte-carlo-plots canvas").length,
      slot: !!document.querySelector("#monte-carlo-form + #job"),
    }));
    assert(shown.id === json.id, `page shows id ${shown.id}, the API ${json.id}`);
    const growing = json.classification.filter((c) => c === "growing").length;
    assert(shown.growing.startsWith(`${growing} of 6`), `growing: ${shown.growing}`);
    assert(shown.runs.startsWith("6 sustained-slamming runs") && shown.canvases >= 1 && shown.slot, JSON.stringify(shown));
    const report = await fetch(new URL(shown.report, base));
    assert(report.status === 200 && (await report.text()).includes("Monte Carlo"), `report ${report.status}`);
    // The job's link carries the study: opened elsewhere it restores both forms.
    const jobLink = page.url();
    assert(jobLink.includes("kind=sustained-monte-carlo") && jobLink.includes("&body="), `job link ${jobLink}`);
    const other = await context.newPage();
    try {
      await other.goto(jobLink);
      await other.waitForFunction(() => !document.getElementById("monte-carlo-result").hidden, null, { timeout: 60_000 });
      const restored = [await other.inputValue("#mc-seeds"), await other.inputValue("#u-spans"), await other.textContent("#monte-carlo-id")];
      assert(restored.join() === ["6", "2", json.id].join(), `restored ${restored}`);
    } finally {
      await other.close();
    }
    // The same study again is answered from the cache at once: the address becomes a link that
    // runs it (never the earlier job's), and opened elsewhere it shows the same study.
    await page.click("#run-monte-carlo");
    await page.waitForFunction(() => location.hash.startsWith("#monte-carlo="), null, { timeout: T });
    const cachedLink = page.url();
    const third = await context.newPage();
    try {
      await third.goto(cachedLink);
      await third.waitForFunction(() => !document.getElementById("monte-carlo-result").hidden, null, { timeout: 60_000 });
      assert((await third.textContent("#monte-carlo-id")) === json.id && (await third.inputValue("#mc-seeds")) === "6", "the study's link");
    } finally {
      await third.close();
    }
    // Bad input is said at its field: the study's own, and the run's (`/run/...`) at the run form's.
    await page.fill("#mc-rms_m", "5");
    await page.fill("#u-physical-span_m", "-1");
    await page.click("#run-monte-carlo");
    await page.waitForSelector('#mc-rms_m[aria-invalid="true"]', { timeout: T });
    await page.waitForSelector('#u-physical-span_m[aria-invalid="true"]', { timeout: T });
    const [rms, span] = [await messagesAt("#mc-rms_m"), await messagesAt("#u-physical-span_m")];
    assert(rms.messages.length === 1 && rms.messages[0].includes("0.1") && rms.sameRow, `rms: ${JSON.stringify(rms)}`);
    assert(span.messages.length === 1 && span.sameRow, `span: ${JSON.stringify(span)}`);
    // The study still shown is said to be the previous inputs', not the forms'.
    const stale = await staleNote("#monte-carlo-result");
    assert(stale?.includes("previous"), `the refused study left the previous result unmarked: ${stale}`);
    await page.fill("#u-physical-span_m", "6.1");
    await page.fill("#mc-rms_m", "0.002");
    // A run from the run form clears the study's problems too.
    await page.click("#run-sustained");
    await page.waitForFunction(() => document.getElementById("monte-carlo-errors").hidden && !document.querySelector('#u-physical-span_m[aria-invalid="true"]'), null, { timeout: T });
  });

  await step("monte-carlo-job-link", async () => {
    // A study started by the API: its job's link shows its distribution.
    const run = datumSkip({ p: 0.0, spans: 2 });
    const { status, json } = await api("/v1/studies/sustained-monte-carlo", { run, seeds: 3, rms_m: 0.002, async: true });
    assert(status === 202, `Monte Carlo job: ${status}`);
    const other = await context.newPage();
    try {
      await other.goto(`${base}/#job=${encodeURIComponent(json.id)}&kind=sustained-monte-carlo`);
      await other.waitForFunction(() => !document.getElementById("monte-carlo-result").hidden && document.querySelector("#monte-carlo-tables table"), null, { timeout: 60_000 });
      const shown = await other.evaluate(() => ({
        runs: document.getElementById("monte-carlo-runs").textContent,
        caption: document.querySelector("#monte-carlo-tables figcaption").textContent,
        rms: document.querySelector('[data-testid="mc-rms"]').textContent,
        report: document.getElementById("monte-carlo-report").getAttribute("href"),
        canvases: document.querySelectorAll("#monte-carlo-plots canvas").length,
      }));
      assert(shown.runs.startsWith("3 sustained-slamming runs"), `runs: ${shown.runs}`);
      assert(!shown.runs.includes("undefined") && shown.caption.includes("2 mm RMS") && shown.rms === "2 mm", `caption: ${shown.caption}`);
      assert(shown.report.endsWith(`/v1/jobs/${json.id}/report`) && shown.canvases >= 1, JSON.stringify(shown));
    } finally {
      await other.close();
    }
  });

  await step("sustained-misalignment", async () => {
    // Generated from its preset: the page's request is the API's (the same id).
    await page.selectOption("#sustained-preset", "datum-skip-misaligned");
    await page.fill("#u-spans", "3");
    await page.uncheck("#u-async");
    assert(await page.isChecked('input[name="misalignment"][value="generated"]'), "the misaligned preset chose generated");
    const before = await page.textContent("#sustained-id");
    await page.click("#run-sustained");
    await page.waitForFunction((before) => document.getElementById("sustained-id").textContent !== before, before, { timeout: T });
    const { status, json } = await api("/v1/sustained-slamming", datumSkip({ p: 0.3, spans: 3, misalignment: { rms_m: 0.002, seed: 7 } }));
    assert(status === 200, `API answered ${status}`);
    const shown = await page.textContent("#sustained-id");
    assert(shown === json.id, `page shows id ${shown}, the API ${json.id}`);
    // The summary says which shaft the run was on.
    const shaft = await page.textContent('[data-testid="sus-misalignment"]');
    assert(shaft === "2 mm RMS, seed 7", `the summary's misalignment: ${shaft}`);
    // A table is typed into a text area, one offset a line or separated by commas; text in
    // it is said at that field by the page, naming the field.
    await page.check('input[name="misalignment"][value="table"]');
    const area = await page.evaluate(() => {
      const el = document.getElementById("u-misalignment-a_m");
      return { tag: el.tagName, placeholder: el.getAttribute("placeholder") ?? "" };
    });
    assert(area.tag === "TEXTAREA" && area.placeholder.length > 0, `the table field: ${JSON.stringify(area)}`);
    await page.fill("#u-misalignment-a_m", "0\n0.001\nabc");
    await page.fill("#u-misalignment-b_m", "0, 0, 0");
    await page.click("#run-sustained");
    await page.waitForSelector('#u-misalignment-a_m[aria-invalid="true"]', { timeout: T });
    const said = await page.textContent("#sustained-errors");
    assert(said.includes("Guide A offsets") && said.includes("“abc” is not a number"), `the table's text: ${said}`);
    // A table of the wrong length: the problem, which says how many entries, at its field.
    await page.fill("#u-misalignment-a_m", "0, 0.001");
    await page.fill("#u-misalignment-b_m", "0, 0");
    await page.click("#run-sustained");
    await page.waitForSelector('#u-misalignment-a_m[aria-invalid="true"]', { timeout: T });
    const info = await messagesAt("#u-misalignment-a_m");
    assert(info.messages.length === 1 && info.sameRow && info.messages[0].includes("entries"), `table problem at the field: ${JSON.stringify(info)}`);
    await page.selectOption("#sustained-preset", "datum-skip");
  });

  await step("no-foreign-requests", async () => {
    assert(foreign.length === 0, `requests to other hosts: ${foreign.join(", ")}`);
    assert(consoleErrors.length === 0, `page errors: ${consoleErrors.join("; ")}`);
  });
} catch {
  failed = true;
} finally {
  await context?.close().catch(() => undefined);
  rmSync(profile, { recursive: true, force: true });
  console.log(`figures: ${JSON.stringify(figures)}`);
}
process.exit(failed ? 1 : 0);
