// The metrics table: one row per metric, one column per variant, every number as /v1/compare sent it.
//
// A summary value is a number, a per-joint list (one number per joint, in joint_names order) or a
// small object (statuses: {ok, degraded, failed}; solve_time_us: {p50, p99}). flatten() names each
// number by its path ("peak_dq[joint3]", "statuses.ok"); every cell keeps the exact value in
// data-value (and its tooltip), and shows it to 6 significant digits.

/** [{key, metric, part, value}] of a summary, in the summary's own order. */
export function flatten(summary, jointNames = []) {
  const rows = [];
  for (const [metric, value] of Object.entries(summary)) {
    if (Array.isArray(value)) {
      value.forEach((v, i) => rows.push({ key: `${metric}[${jointNames[i] ?? i}]`, metric, part: jointNames[i] ?? String(i), value: v }));
    } else if (value !== null && typeof value === "object") {
      for (const [part, v] of Object.entries(value)) rows.push({ key: `${metric}.${part}`, metric, part, value: v });
    } else {
      rows.push({ key: metric, metric, part: "", value });
    }
  }
  return rows;
}

export function formatNumber(value) {
  if (typeof value !== "number") return String(value);
  if (Number.isInteger(value)) return String(value);
  if (value === 0) return "0";
  const abs = Math.abs(value);
  return abs >= 1e-3 && abs < 1e6 ? String(Number(value.toPrecision(6))) : value.toExponential(5);
}

/** Fill `table` with the results of one compare (labels as headers). */
export function renderMetrics(table, results, jointNames) {
  const columns = results.map((r) => new Map(flatten(r.summary, jointNames).map((row) => [row.key, row])));
  // Every key of every variant, in first-seen order (variants share the simulator's metric names).
  const keys = [...new Set(columns.flatMap((c) => [...c.keys()]))];
  table.replaceChildren();
  const head = table.createTHead().insertRow();
  head.append(cell("th", "metric"), ...results.map((r) => cell("th", `${r.label} (${r.resolver})`)));
  const body = table.createTBody();
  let previousMetric = null;
  for (const key of keys) {
    const sample = columns.find((c) => c.has(key)).get(key);
    const row = body.insertRow();
    row.dataset.key = key;
    if (sample.metric !== previousMetric) row.classList.add("metric-start");
    previousMetric = sample.metric;
    row.append(cell("th", sample.part ? `${sample.metric} · ${sample.part}` : sample.metric));
    columns.forEach((column, i) => {
      const td = cell("td", "");
      const entry = column.get(key);
      if (entry) {
        td.textContent = formatNumber(entry.value);
        td.dataset.value = JSON.stringify(entry.value);
        td.title = String(entry.value);
      }
      td.dataset.label = results[i].label;
      row.append(td);
    });
  }
}

/** The table as CSV text (exact values, not the rounded ones shown). */
export function metricsCsv(results, jointNames) {
  const columns = results.map((r) => new Map(flatten(r.summary, jointNames).map((row) => [row.key, row.value])));
  const keys = [...new Set(columns.flatMap((c) => [...c.keys()]))];
  const quote = (text) => (/[",\n]/.test(text) ? `"${text.replaceAll('"', '""')}"` : text);
  const lines = [["metric", ...results.map((r) => r.label)].map(quote).join(",")];
  for (const key of keys) lines.push([key, ...columns.map((c) => (c.has(key) ? String(c.get(key)) : ""))].map(quote).join(","));
  return lines.join("\n") + "\n";
}

function cell(tag, text) {
  const element = document.createElement(tag);
  element.textContent = text;
  return element;
}
