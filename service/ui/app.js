// The /ui page: a form for one compare (scenario fields + variants), the run, and its results.
//
// Flow: load the robots (GET v1/robots) and the resolver names (the API's openapi.json), fill the
// form from the URL (state.js), and on Run: write the form into the URL, queue the compare the URL
// describes (POST v1/compare/jobs?series=true: the body of /v1/compare), follow its progress, then
// show the metrics tables (table.js) and the plots (charts.js). Or, in sweep mode, the same
// variants over random goals (sweep.js).
// Problems the API reports (4xx problem details) are listed by field, and the inputs they name are
// marked. document.body gets data-state="idle|running|done|error" (tests and scripts wait on it).

import { ApiError, apiKey, call, getJson, resolverCatalog, setApiKey } from "./api.js";
import { charts, renderCharts, resizeCharts, saveBlob } from "./charts.js";
import { compareBody, PLAN_VARIANT, queryFromState, randomBlock, RANDOM_FIELDS, SCENARIO_FIELDS, stateFromQuery } from "./state.js";
import { downloadRows, progressText, renderStatistics, runSweep, showPlot, sweepSpec } from "./sweep.js";
import { metricsCsv, renderMetrics } from "./table.js";

/** Samples per run in the plots (the default run has 401; long or fine runs are decimated). */
const MAX_POINTS = 2000;
/** How often a running job's status is read, ms. */
const POLL_MS = 300;
const FINISHED = ["done", "failed", "cancelled"];

const $ = (selector) => document.querySelector(selector);
const form = $("#compare-form");
const variantList = $("#variant-list");
const inputs = {
  robot: $("#robot"),
  duration: $("#duration"),
  control_period: $("#control_period"),
  stribeck_velocity: $("#stribeck_velocity"),
  "friction.mode": $("#friction_mode"),
  plant: $("#plant"),
};
const randomInputs = Object.fromEntries(Object.keys(RANDOM_FIELDS).map((name) => [name, $(`#random_${name}`)]));

let catalog = {};
let lastResponse = null;
let lastBody = null;
let lastSweep = null;
let running = false;
let cancelRequested = false;

function setState(state) {
  document.body.dataset.state = state;
}

// ---- messages ---------------------------------------------------------------------------------

function showMessages(lines, kind = "error") {
  const box = $("#messages");
  box.replaceChildren(...lines.map((text) => {
    const p = document.createElement("p");
    p.className = kind;
    p.textContent = text;
    return p;
  }));
}

/**
 * Mark the inputs an error names: "control_period", "friction.mode", "resolvers[1].qp.margin"; for a
 * sweep spec "scenario.control_period", "variants[1].qp.margin", "random.count".
 */
function markFields(fields) {
  form.querySelectorAll(".invalid").forEach((el) => el.classList.remove("invalid"));
  for (const raw of fields) {
    const field = raw.replace(/^scenario\./, "");
    const random = /^random\.(\w+)/.exec(field);
    if (random && randomInputs[random[1]]) {
      randomInputs[random[1]].classList.add("invalid");
      continue;
    }
    const variant = /^(?:resolvers|variants)\[(\d+)\](?:\.(\w+))?/.exec(field);
    if (variant) {
      const row = variantList.children[Number(variant[1])];
      if (!row) continue;
      const part = variant[2];
      const target = part === "resolver" ? ".resolver" : part === "label" ? ".label" : part ? ".params" : null;
      (target ? row.querySelector(target) : row).classList.add("invalid");
      continue;
    }
    const name = Object.keys(SCENARIO_FIELDS).find((n) => field === n || field.startsWith(`${n}.`) || field.startsWith(`${n}[`));
    if (name) inputs[name].classList.add("invalid");
  }
}

// ---- variants -----------------------------------------------------------------------------------

function addVariant(entry = { resolver: "pinv" }) {
  const row = $("#variant-template").content.firstElementChild.cloneNode(true);
  const select = row.querySelector(".resolver");
  const names = Object.keys(catalog);
  if (!names.includes(entry.resolver)) names.push(entry.resolver); // kept so the API can name it
  for (const name of names) select.append(new Option(name, name));
  select.value = entry.resolver;
  row.querySelector(".label").value = entry.label ?? "";
  const block = entry[entry.resolver];
  row.querySelector(".params").value = block === undefined ? "" : JSON.stringify(block);
  // Keys other than resolver, label and the block go back on the wire untouched (the API judges them).
  const extra = Object.fromEntries(Object.entries(entry).filter(([k]) => !["resolver", "label", entry.resolver].includes(k)));
  row.dataset.extra = JSON.stringify(extra);
  const showDefaults = () => {
    const defaults = catalog[select.value]?.defaults;
    row.querySelector(".params").placeholder = defaults && Object.keys(defaults).length
      ? `defaults: ${JSON.stringify(defaults)}` : "no parameters";
  };
  select.addEventListener("change", showDefaults);
  showDefaults();
  row.querySelector(".remove").addEventListener("click", () => {
    row.remove();
    renumberVariants();
  });
  variantList.append(row);
  renumberVariants();
}

function renumberVariants() {
  [...variantList.children].forEach((row, i) => {
    row.dataset.index = i;
    row.querySelector(".remove").disabled = variantList.children.length <= 1;
  });
}

/** The variants as compare entries; a parameter block that is not a JSON object is an error naming its field. */
function readVariants() {
  const errors = [];
  const variants = [...variantList.children].map((row, i) => {
    const resolver = row.querySelector(".resolver").value;
    const entry = { resolver, ...JSON.parse(row.dataset.extra || "{}") };
    const label = row.querySelector(".label").value.trim();
    if (label) entry.label = label;
    const text = row.querySelector(".params").value.trim();
    if (text) {
      try {
        const block = JSON.parse(text);
        if (block === null || typeof block !== "object" || Array.isArray(block)) throw new Error("expected a JSON object");
        entry[resolver] = block;
      } catch (error) {
        errors.push({ field: `resolvers[${i}].${resolver}`, message: `parameters are not a JSON object (${error.message})` });
      }
    }
    return entry;
  });
  return { variants, errors };
}

// ---- state <-> form -------------------------------------------------------------------------------

function mode() {
  return form.querySelector("input[name=mode]:checked").value;
}

function showMode() {
  const sweep = mode() === "sweep";
  $("#sweep-fields").hidden = !sweep;
  $("#run").textContent = sweep ? "Run sweep" : "Run compare";
}

function readState() {
  const scenario = {};
  for (const [name, input] of Object.entries(inputs)) scenario[name] = input.value.trim();
  const random = {};
  for (const [name, input] of Object.entries(randomInputs)) random[name] = input.value.trim();
  const { variants, errors } = readVariants();
  return { state: { scenario, variants, mode: mode(), random }, errors };
}

function applyState(state) {
  for (const [name, input] of Object.entries(inputs)) {
    const value = state.scenario[name] ?? "";
    if (input.tagName === "SELECT" && value && ![...input.options].some((o) => o.value === value)) {
      input.append(new Option(value, value)); // an unknown value from a link stays visible, for the API to judge
    }
    input.value = value || (name === "robot" ? input.value : "");
  }
  variantList.replaceChildren();
  state.variants.forEach((entry) => addVariant(entry));
  form.querySelector(`input[name=mode][value=${state.mode}]`).checked = true;
  for (const [name, input] of Object.entries(randomInputs)) input.value = state.random[name] ?? "";
  showMode();
}

// ---- run --------------------------------------------------------------------------------------------

async function run() {
  if (running) return;
  const { state, errors } = readState();
  history.replaceState(null, "", `?${queryFromState(state)}`);
  if (errors.length) {
    showMessages(errors.map((e) => `${e.field}: ${e.message}`));
    markFields(errors.map((e) => e.field));
    setState("error");
    return;
  }
  showMessages([]);
  markFields([]);
  setState("running");
  running = true;
  $("#run").disabled = true;
  const bar = $("#progress progress");
  bar.removeAttribute("value"); // indeterminate until the job reports its progress
  $("#progress").hidden = false;
  try {
    if (state.mode === "sweep") await sweep(state, bar);
    else await compare(state, bar);
    setState("done");
  } catch (error) {
    if (!(error instanceof ApiError)) throw error;
    showMessages(error.lines());
    markFields(error.fields());
    setState("error");
  } finally {
    running = false;
    $("#progress").hidden = true;
    $("#cancel").hidden = true;
    $("#run").disabled = false;
  }
}

/**
 * The compare as a queued job (POST v1/compare/jobs, the body of /v1/compare): its progress from
 * GET v1/jobs/{id} (0-1; the resolvers run in turn), Cancel deletes it; the result is the body
 * /v1/compare would have answered, series included.
 */
async function compare(state, bar) {
  const body = compareBody(state);
  const n = body.resolvers.length;
  cancelRequested = false;
  $("#cancel").hidden = false;
  let job = await getJson(`v1/compare/jobs?series=true&max_points=${MAX_POINTS}`, { method: "POST", body });
  let deleted = false;
  const started = performance.now();
  for (;;) {
    bar.max = 1;
    bar.value = job.progress;
    const seconds = ((performance.now() - started) / 1000).toFixed(1);
    $("#progress-text").textContent = `compare ${job.state}: ${Math.round(100 * job.progress)} % of ${n} `
      + `simulation${n > 1 ? "s" : ""}, ${seconds} s`;
    if (FINISHED.includes(job.state)) break;
    await new Promise((resolve) => setTimeout(resolve, POLL_MS));
    if (cancelRequested && !deleted) {
      deleted = true;
      job = await getJson(job.links.self, { method: "DELETE" });
    } else {
      job = await getJson(job.links.self);
    }
  }
  if (job.state !== "done") {
    throw new ApiError({ status: 0, title: `Compare ${job.state}`, detail: job.error || `the compare was ${job.state}`, errors: [] });
  }
  lastResponse = job.result;
  lastBody = body;
  $("#sweep-results").hidden = true;
  showResults(job.result);
}

/** A sweep job: progress from its status (runs done of total, ETA); Cancel deletes it. */
async function sweep(state, bar) {
  const spec = sweepSpec(compareBody(state), randomBlock(state));
  cancelRequested = false;
  $("#cancel").hidden = false;
  const status = await runSweep(spec, {
    cancelled: () => cancelRequested,
    onStatus: (s) => {
      bar.max = Math.max(1, s.runs_total);
      bar.value = s.runs_done;
      $("#progress-text").textContent = progressText(s);
    },
  });
  lastSweep = status;
  $("#results").hidden = true;
  showSweep(status);
  if (status.state === "failed") throw new ApiError({ status: 500, title: "Sweep failed", detail: status.error || "the sweep failed", errors: [] });
}

function showSweep(status) {
  $("#sweep-results").hidden = false;
  $("#sweep-summary").textContent = `Sweep ${status.id}: ${status.state}, ${status.runs_done} of ${status.runs_total} runs `
    + `(engine ${status.engine}).`;
  renderStatistics($("#statistics"), status.statistics || []);
  const metrics = Object.keys(status.links.plots || {});
  const select = $("#sweep-metric");
  select.replaceChildren(...metrics.map((m) => new Option(m, m)));
  $("#sweep-plot-block").hidden = !metrics.length;
  if (metrics.length) showPlot($("#sweep-plot"), status, select.value).catch(reportError);
}

function reportError(error) {
  if (!(error instanceof ApiError)) throw error;
  showMessages(error.lines());
}

function showResults(response) {
  $("#results").hidden = false;
  const jointNames = response.results[0].joint_names;
  const s = response.scenario;
  $("#scenario-ran").textContent = `Ran: robot ${lastBody.robot ?? "default"}, ${s.duration} s at h = ${s.control_period} s, `
    + `window [${(s.window ?? []).join(", ")}] s, v_s = ${s.stribeck_velocity} rad/s, friction ${s.friction?.mode}, `
    + `plant ${s.plant}.`;
  renderMetrics($("#metrics"), $("#joint-metrics"), response.results, jointNames);
  const joint = $("#joint");
  const selected = joint.value;
  joint.replaceChildren(new Option("all joints", "all"), ...jointNames.map((name, i) => new Option(name, String(i))));
  joint.value = [...joint.options].some((o) => o.value === selected) ? selected : "all";
  drawCharts();
  const csv = $("#series-csv");
  csv.replaceChildren(...response.results.map((r, i) => {
    const button = document.createElement("button");
    button.type = "button";
    button.textContent = `Series ${r.label} (CSV)`;
    button.addEventListener("click", () => downloadSeriesCsv(i));
    return button;
  }));
}

function drawCharts() {
  if (!lastResponse) return;
  const value = $("#joint").value;
  renderCharts($("#charts"), lastResponse, value === "all" ? null : Number(value));
}

// ---- downloads -------------------------------------------------------------------------------------

function downloadJson() {
  saveBlob(new Blob([JSON.stringify(lastResponse, null, 1)], { type: "application/json" }), "compare.json");
}

function downloadMetricsCsv() {
  saveBlob(new Blob([metricsCsv(lastResponse.results, lastResponse.results[0].joint_names)], { type: "text/csv" }), "compare-metrics.csv");
}

/** The full series of one variant as the API's CSV (POST v1/simulate?format=csv: the same run again). */
async function downloadSeriesCsv(i) {
  const { resolvers, ...scenario } = lastBody;
  await downloadFromApi(`v1/simulate?format=csv&max_points=${MAX_POINTS}`, { ...scenario, ...resolvers[i], label: undefined },
    `simulation-${lastResponse.results[i].label}.csv`, "text/csv");
}

/** The server's side-by-side figure (POST v1/compare?format=png: the same compare again). */
async function downloadFigure() {
  await downloadFromApi("v1/compare?format=png", lastBody, "compare.png", "image/png");
}

async function downloadFromApi(path, body, filename, accept) {
  setState("running");
  $("#progress").hidden = false;
  $("#progress-text").textContent = `preparing ${filename} on the server`;
  try {
    const response = await call(path, { method: "POST", body: JSON.parse(JSON.stringify(body)), accept });
    saveBlob(await response.blob(), filename);
    setState("done");
  } catch (error) {
    if (!(error instanceof ApiError)) throw error;
    showMessages(error.lines());
    setState("error");
  } finally {
    $("#progress").hidden = true;
  }
}

// ---- start --------------------------------------------------------------------------------------------

async function loadRobots() {
  const robots = await getJson("v1/robots");
  for (const robot of robots.robots) inputs.robot.append(new Option(`${robot.name} (${robot.dof} joints)`, robot.name));
  inputs.robot.value = robots.default;
}

async function describeRobot() {
  const name = inputs.robot.value;
  if (!name) return;
  const robot = await getJson(`v1/robots/${encodeURIComponent(name)}`);
  inputs.stribeck_velocity.placeholder = `default ${robot.stribeck_velocity}`;
  inputs.robot.title = robot.description;
}

async function start() {
  setState("loading");
  let ready = false;
  form.addEventListener("submit", (event) => {
    event.preventDefault(); // never the browser's own form submission
    if (ready) run();
  });
  $("#api_key").value = apiKey();
  $("#api_key").addEventListener("change", (event) => setApiKey(event.target.value.trim()));
  const fromUrl = stateFromQuery(location.search);
  try {
    [catalog] = await Promise.all([resolverCatalog(), loadRobots()]);
    applyState(fromUrl);
    await describeRobot();
  } catch (error) {
    if (!(error instanceof ApiError)) throw error;
    applyState(fromUrl);
    const needsKey = error.problem.status === 401;
    if (needsKey) $("#connection").open = true;
    showMessages([...error.lines(), needsKey ? "Set the API key under Connection and reload." : ""].filter(Boolean));
    setState("error");
    return;
  }
  inputs.robot.addEventListener("change", () => describeRobot().catch((e) => showMessages(e.lines ? e.lines() : [String(e)])));
  $("#add-variant").addEventListener("click", () => addVariant({ resolver: Object.keys(catalog)[0] ?? "pinv" }));
  $("#add-plan").addEventListener("click", () => addVariant(structuredClone(PLAN_VARIANT)));
  $("#joint").addEventListener("change", drawCharts);
  $("#download-json").addEventListener("click", downloadJson);
  $("#download-metrics-csv").addEventListener("click", downloadMetricsCsv);
  $("#download-figure").addEventListener("click", downloadFigure);
  form.querySelectorAll("input[name=mode]").forEach((radio) => radio.addEventListener("change", showMode));
  $("#cancel").addEventListener("click", () => {
    cancelRequested = true;
    $("#progress-text").textContent = "cancelling (a compare stops within 1 % of its run, a sweep after the runs in flight)";
  });
  $("#sweep-metric").addEventListener("change", () => showPlot($("#sweep-plot"), lastSweep, $("#sweep-metric").value).catch(reportError));
  for (const kind of ["json", "csv", "parquet"]) {
    $(`#download-rows-${kind}`).addEventListener("click", () => downloadRows(lastSweep, kind).catch(reportError));
  }
  $("#download-statistics").addEventListener("click", () => saveBlob(
    new Blob([JSON.stringify(lastSweep, null, 1)], { type: "application/json" }), `sweep-${lastSweep.id}.json`));
  window.addEventListener("resize", () => resizeCharts($("#charts")));
  if (fromUrl.errors.length) {
    showMessages(fromUrl.errors);
    setState("error");
    return;
  }
  ready = true;
  setState("idle");
  if (fromUrl.run) await run();
}

// For tests and the browser console: the last compare answer and the drawn charts ({id, title, plot}).
window.stribeckDashboard = { lastResponse: () => lastResponse, lastSweep: () => lastSweep, plots: () => charts() };

start();
