// Interactive plots of one compare (uPlot): per variant, joint velocities with the +-v_s band shaded
// and motor torques; for all variants together, the end-effector tracking error.
//
// Units are the wire's: s, rad/s, N m, m, rad. The series are the ones /v1/compare?series=true
// returned (the simulator's samples, one per control period, decimated to about max_points).

import uPlot from "./vendor/uplot/uPlot.esm.js";

const PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2"];
const BAND_FILL = "rgba(120, 120, 120, 0.18)";
const SYNC_KEY = "stribeck-compare";

/** All uPlot instances drawn by the last render, with a title each (for PNG export and resizing). */
let drawn = [];

export function charts() {
  return drawn;
}

export function clearCharts(container) {
  for (const { plot } of drawn) plot.destroy();
  drawn = [];
  container.replaceChildren();
}

/**
 * Draw the plots of `response` (a /v1/compare answer with series) into `container`.
 * `joint`: a joint index, or null for all joints.
 */
export function renderCharts(container, response, joint) {
  clearCharts(container);
  const { scenario, results } = response;
  const vs = scenario.stribeck_velocity;
  const window = scenario.window;
  const jointNames = results[0].joint_names;
  const joints = joint === null ? jointNames.map((_, i) => i) : [joint];

  results.forEach((result, v) => {
    const s = result.series;
    const velocity = [
      ...joints.map((j, n) => line(`dq ${jointNames[j]}`, column(s.dq, j), color(joint === null ? n : v))),
      // With one joint shown, the command beside the measured rate: where they part, the servo lags or sticks.
      ...(joint === null ? [] : [line(`dq_cmd ${jointNames[joint]}`, column(s.dq_cmd, joint), "#555", [6, 4])]),
    ];
    add(container, {
      id: `velocity-${v}`,
      title: `Joint velocities: ${result.label}`,
      yLabel: "joint velocity, rad/s",
      t: s.t, lines: velocity, window, band: vs,
    });
    add(container, {
      id: `torque-${v}`,
      title: `Motor torques: ${result.label}`,
      yLabel: "motor torque, N m",
      t: s.t, lines: joints.map((j, n) => line(`tau ${jointNames[j]}`, column(s.tau, j), color(joint === null ? n : v))),
      window,
    });
  });
  const t = results[0].series.t;
  add(container, {
    id: "tracking-position",
    title: "End-effector tracking error, position",
    yLabel: "position error, m",
    t, lines: results.map((r, v) => line(r.label, r.series.tracking_error_position, color(v))), window,
  });
  add(container, {
    id: "tracking-orientation",
    title: "End-effector tracking error, orientation",
    yLabel: "orientation error, rad",
    t, lines: results.map((r, v) => line(r.label, r.series.tracking_error_orientation, color(v))), window,
  });
}

function color(i) {
  return PALETTE[i % PALETTE.length];
}

function column(rows, j) {
  return rows.map((row) => row[j]);
}

function line(label, values, stroke, dash) {
  return { label, values, stroke, dash };
}

function add(container, { id, title, yLabel, t, lines, window, band }) {
  const figure = document.createElement("figure");
  figure.className = "chart";
  figure.dataset.chart = id;
  const download = document.createElement("button");
  download.type = "button";
  download.textContent = "PNG";
  download.className = "chart-png";
  download.title = `Download "${title}" as PNG`;
  figure.append(download);
  container.append(figure);

  const options = {
    title,
    width: chartWidth(container),
    height: 260,
    scales: {
      x: { time: false },
      // Keep the band in view: at least +-1.5 v_s around zero.
      y: band ? { range: (u, min, max) => uPlot.rangeNum(Math.min(min, -1.5 * band), Math.max(max, 1.5 * band), 0.05, true) } : {},
    },
    axes: [{ label: "t, s" }, { label: yLabel, size: 70 }],
    series: [{ label: "t, s" }, ...lines.map((l) => ({ label: l.label, stroke: l.stroke, width: 1.25, dash: l.dash, points: { show: false } }))],
    cursor: { sync: { key: SYNC_KEY } },
    hooks: {
      drawClear: [(u) => band && shadeBand(u, band)],
      draw: [(u) => windowLines(u, window)],
    },
  };
  const plot = new uPlot(options, [t, ...lines.map((l) => l.values)], figure);
  download.addEventListener("click", () => downloadPng(plot, title, lines, `${id}.png`));
  drawn.push({ id, title, plot });
}

function chartWidth(container) {
  return Math.max(320, Math.min(container.clientWidth || 900, 1200) - 16);
}

export function resizeCharts(container) {
  const width = chartWidth(container);
  for (const { plot } of drawn) plot.setSize({ width, height: 260 });
}

/** Fill |y| < v_s across the plot area, under the grid and the lines. */
function shadeBand(u, vs) {
  const { ctx, bbox } = u;
  const top = Math.max(bbox.top, u.valToPos(vs, "y", true));
  const bottom = Math.min(bbox.top + bbox.height, u.valToPos(-vs, "y", true));
  if (bottom <= top) return;
  ctx.save();
  ctx.fillStyle = BAND_FILL;
  ctx.fillRect(bbox.left, top, bbox.width, bottom - top);
  ctx.restore();
}

/** Dashed vertical lines at t1 and t2 (the optimisation window), labelled. */
function windowLines(u, window) {
  if (!window) return;
  const { ctx, bbox } = u;
  ctx.save();
  ctx.strokeStyle = "#444";
  ctx.fillStyle = "#444";
  ctx.setLineDash([4, 4]);
  ctx.lineWidth = uPlot.pxRatio;
  ctx.font = `${11 * uPlot.pxRatio}px sans-serif`;
  window.forEach((time, i) => {
    const x = u.valToPos(time, "x", true);
    if (x < bbox.left || x > bbox.left + bbox.width) return;
    ctx.beginPath();
    ctx.moveTo(x, bbox.top);
    ctx.lineTo(x, bbox.top + bbox.height);
    ctx.stroke();
    ctx.fillText(`t${i + 1} = ${time} s`, x + 3 * uPlot.pxRatio, bbox.top + 12 * uPlot.pxRatio);
  });
  ctx.restore();
}

/** The chart as a PNG: its title, the canvas as drawn (band, window lines, axes) and a legend. */
function downloadPng(plot, title, lines, filename) {
  const source = plot.ctx.canvas;
  const ratio = uPlot.pxRatio;
  const lineHeight = 18 * ratio;
  const image = document.createElement("canvas");
  image.width = source.width;
  image.height = source.height + 2 * lineHeight + lineHeight * Math.ceil(lines.length / 4);
  const ctx = image.getContext("2d");
  ctx.fillStyle = "#fff";
  ctx.fillRect(0, 0, image.width, image.height);
  ctx.fillStyle = "#000";
  ctx.font = `bold ${14 * ratio}px sans-serif`;
  ctx.fillText(title, 8 * ratio, lineHeight);
  ctx.drawImage(source, 0, 1.5 * lineHeight);
  ctx.font = `${12 * ratio}px sans-serif`;
  const legendTop = source.height + 2.5 * lineHeight;
  const columnWidth = image.width / 4;
  lines.forEach((l, i) => {
    const x = (i % 4) * columnWidth + 8 * ratio;
    const y = legendTop + Math.floor(i / 4) * lineHeight;
    ctx.fillStyle = l.stroke;
    ctx.fillRect(x, y - 9 * ratio, 14 * ratio, 4 * ratio);
    ctx.fillStyle = "#000";
    ctx.fillText(l.label, x + 20 * ratio, y);
  });
  image.toBlob((blob) => saveBlob(blob, filename), "image/png");
}

export function saveBlob(blob, filename) {
  const url = URL.createObjectURL(blob);
  const a = document.createElement("a");
  a.href = url;
  a.download = filename;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}
