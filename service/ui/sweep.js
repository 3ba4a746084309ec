// A sweep of the page's variants over seeded random goals (POST v1/sweeps), its progress while it
// runs (GET v1/sweeps/{id}: runs done, ETA) and, once done, its paired statistics, the ECDF figure
// of one metric and the rows as downloads. All of it is the sweep API's (docs/sweeps.md).

import { call, getJson } from "./api.js";
import { saveBlob } from "./charts.js";
import { formatNumber } from "./table.js";

const POLL_MS = 500;
const FINISHED = ["done", "failed", "cancelled"];

/** The sweep spec of a compare body: its scenario fields as the base scenario, its entries as variants. */
export function sweepSpec(compareBody, random) {
  const { resolvers, ...scenario } = compareBody;
  return { variants: resolvers, scenario, random, engine: "local" };
}

/**
 * Start the sweep and poll it until it is finished; `onStatus(status)` is called after each poll.
 * Resolves to the last status. `cancelled()` says whether the operator asked to stop (then DELETE).
 */
export async function runSweep(spec, { onStatus, cancelled }) {
  let status = await getJson("v1/sweeps", { method: "POST", body: spec });
  let deleted = false;
  onStatus(status);
  while (!FINISHED.includes(status.state)) {
    await new Promise((resolve) => setTimeout(resolve, POLL_MS));
    if (cancelled() && !deleted) {
      deleted = true;
      status = await getJson(status.links.self, { method: "DELETE" });
    } else {
      status = await getJson(status.links.self);
    }
    onStatus(status);
  }
  return status;
}

export function progressText(status) {
  const eta = status.eta_seconds == null ? "" : `, about ${Math.ceil(status.eta_seconds)} s to go`;
  return `sweep ${status.state}: ${status.runs_done} of ${status.runs_total} runs${eta}`;
}

const COLUMNS = [
  ["metric", "metric"], ["a", "a"], ["b", "b"], ["n", "n"], ["mean_difference", "mean b − a"],
  ["median_difference", "median b − a"], ["ci95", "95 % CI of the mean"], ["win_rate", "b wins"],
  ["wins", "wins"], ["ties", "ties"],
];

/** The statistics table: one row per (metric, a, b), every number exact in data-value. */
export function renderStatistics(table, statistics) {
  table.replaceChildren();
  const head = table.createTHead().insertRow();
  for (const [, title] of COLUMNS) {
    const th = document.createElement("th");
    th.textContent = title;
    head.append(th);
  }
  const body = table.createTBody();
  for (const entry of statistics) {
    const row = body.insertRow();
    row.dataset.key = `${entry.metric}:${entry.a}:${entry.b}`;
    for (const [field] of COLUMNS) {
      const td = row.insertCell();
      td.dataset.field = field;
      const value = entry[field];
      td.dataset.value = JSON.stringify(value);
      if (Array.isArray(value)) td.textContent = `[${value.map(formatNumber).join(", ")}]`;
      else td.textContent = value === null ? "–" : formatNumber(value);
      td.title = JSON.stringify(value);
    }
  }
}

/** Show the server's ECDF figure of `metric` (fetched with the API key, so it works with one). */
export async function showPlot(image, status, metric) {
  const url = status.links.plots[metric];
  if (!url) return;
  const blob = await (await call(url, { accept: "image/png" })).blob();
  if (image.src.startsWith("blob:")) URL.revokeObjectURL(image.src);
  image.src = URL.createObjectURL(blob);
  image.alt = `ECDF of ${metric} per variant`;
}

export async function downloadRows(status, kind) {
  const link = { json: status.links.rows, csv: status.links.rows_csv, parquet: status.links.rows_parquet }[kind];
  const response = await call(link, { accept: "*/*" });
  saveBlob(await response.blob(), `sweep-${status.id}-rows.${kind}`);
}
