// The metrics tables: every number of each run's summary, as /v1/compare sent it.
//
// A summary value is a number, a per-joint list (one number per joint, in joint_names order) or a
// small object (statuses: {ok, degraded, failed}; solve_time_us: {p50, p99}). flatten() names each
// number by its path ("peak_dq[joint3]", "statuses.ok"). Numbers and objects go to the first table
// (one row per number, one column per variant); per-joint lists to the second (one row per metric
// and variant, one column per joint). Every cell keeps the exact value in data-value (and its
// tooltip) and shows it to 6 significant digits.

/** [{key, metric, part, value, perJoint}] of a summary, in the summary's own order. */
export function flatten(summary, jointNames = []) {
  const rows = [];
  for (const [metric, value] of Object.entries(summary)) {
    if (Array.isArray(value)) {
      value.forEach((v, i) => {
        const joint = jointNames[i] ?? String(i);
        rows.push({ key: `${metric}[${joint}]`, metric, part: joint, value: v, perJoint: true });
      });
    } else if (value !== null && typeof value === "object") {
      for (const [part, v] of Object.entries(value)) rows.push({ key: `${metric}.${part}`, metric, part, value: v, perJoint: false });
    } else {
      rows.push({ key: metric, metric, part: "", value, perJoint: false });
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

/** Fill the two tables with the results of one compare. */
export function renderMetrics(scalarTable, jointTable, results, jointNames) {
  const flat = results.map((r) => flatten(r.summary, jointNames));
  const columns = flat.map((rows) => new Map(rows.map((row) => [row.key, row])));
  // Every key of every variant, in first-seen order (variants share the simulator's metric names).
  const all = [...new Map(flat.flat().map((row) => [row.key, row])).values()];

  scalarTable.replaceChildren();
  const head = scalarTable.createTHead().insertRow();
  head.append(cell("th", "metric"), ...results.map((r) => cell("th", `${r.label} (${r.resolver})`)));
  const body = scalarTable.createTBody();
  let previous = null;
  for (const sample of all.filter((row) => !row.perJoint)) {
    const row = body.insertRow();
    row.dataset.key = sample.key;
    if (sample.metric !== previous) row.classList.add("metric-start");
    previous = sample.metric;
    row.append(cell("th", sample.part ? `${sample.metric} · ${sample.part}` : sample.metric));
    columns.forEach((column, i) => row.append(valueCell(column.get(sample.key), sample.key, results[i].label)));
  }

  jointTable.replaceChildren();
  const jointHead = jointTable.createTHead().insertRow();
  jointHead.append(cell("th", "per joint"), cell("th", "variant"), ...jointNames.map((name) => cell("th", name)));
  const jointBody = jointTable.createTBody();
  const metrics = [...new Set(all.filter((row) => row.perJoint).map((row) => row.metric))];
  for (const metric of metrics) {
    results.forEach((result, i) => {
      const row = jointBody.insertRow();
      if (i === 0) row.classList.add("metric-start");
      row.append(cell("th", i === 0 ? metric : ""), cell("th", result.label));
      for (const joint of jointNames) {
        const key = `${metric}[${joint}]`;
        row.append(valueCell(columns[i].get(key), key, result.label));
      }
    });
  }
}

function valueCell(entry, key, label) {
  const td = cell("td", "");
  td.dataset.key = key;
  td.dataset.label = label;
  if (entry) {
    td.textContent = formatNumber(entry.value);
    td.dataset.value = JSON.stringify(entry.value);
    td.title = String(entry.value);
  }
  return td;
}

/** The summaries as CSV text: one row per number (flatten's keys), one column per variant, exact values. */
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
