// Yaw moment diagram (Milliken Moment Method) figures from a YMD result (SPEC §6, §7).

import { metricLines } from "../metrics.js";
import { STANDARD_GRAVITY_MPS2, fmt } from "../units.js";

const WHEELS = ["FL", "FR", "RL", "RR"];
const WHEEL_QUANTITIES = [
  ["fz_N", "Fz", "N"],
  ["alpha_deg", "α", "deg"],
  ["kappa", "κ", ""],
];

/**
 * Yaw moment coefficient grid C_N = N / (m·g·L), or null when it cannot be formed.
 * @param {Object} result YMD result JSON.
 * @param {Object|null} setup the setup JSON (mass.total_kg, geometry.wheelbase_m), if known.
 */
export function yawMomentCoefficient(result, setup) {
  const points = result.points ?? {};
  for (const key of ["yaw_moment_coefficient", "cn", "c_n"]) if (Array.isArray(points[key])) return points[key];
  const mass = setup?.mass?.total_kg;
  const wheelbase = setup?.geometry?.wheelbase_m;
  if (!(mass > 0) || !(wheelbase > 0)) return null;
  const scale = 1 / (mass * STANDARD_GRAVITY_MPS2 * wheelbase);
  return points.yaw_moment_Nm.map((row) => row.map((n) => (n === null ? null : n * scale)));
}

function converged(result, i, j) {
  const flags = result.points?.converged;
  return !flags || Boolean(flags[i]?.[j]);
}

/**
 * The trim line: points with N = 0, one per steer angle (SPEC §6).
 *
 * Uses the result's own `trim_line` (under `metrics` or at top level) when present; otherwise
 * interpolates N linearly between the two converged β neighbours that bracket zero.
 * @returns {{steer_deg: number[], beta_deg: number[], ay_mps2: number[]}}
 */
export function trimLine(result) {
  const given = result.metrics?.trim_line ?? result.trim_line;
  if (given && Array.isArray(given.ay_mps2)) return given;
  const { beta_deg: betas, steer_deg: steers } = result.grid;
  const ay = result.points.ay_mps2;
  const yaw = result.points.yaw_moment_Nm;
  const out = { steer_deg: [], beta_deg: [], ay_mps2: [] };
  steers.forEach((steer, j) => {
    for (let i = 0; i + 1 < betas.length; i += 1) {
      if (!converged(result, i, j) || !converged(result, i + 1, j)) continue;
      const n0 = yaw[i][j];
      const n1 = yaw[i + 1][j];
      if (n0 === null || n1 === null || n0 === n1 || Math.sign(n0) === Math.sign(n1)) {
        if (n0 === 0) {
          out.steer_deg.push(steer);
          out.beta_deg.push(betas[i]);
          out.ay_mps2.push(ay[i][j]);
        }
        continue;
      }
      const t = n0 / (n0 - n1);
      out.steer_deg.push(steer);
      out.beta_deg.push(betas[i] + t * (betas[i + 1] - betas[i]));
      out.ay_mps2.push(ay[i][j] + t * (ay[i + 1][j] - ay[i][j]));
    }
  });
  return out;
}

function hoverColumns() {
  const columns = ["beta_deg", "steer_deg", "ay_g", "yaw_moment_Nm", "roll_deg", "throttle"];
  for (const [key] of WHEEL_QUANTITIES) for (const wheel of WHEELS) columns.push(`${key}_${wheel}`);
  return columns;
}

function pointState(result, i, j) {
  const g = STANDARD_GRAVITY_MPS2;
  const row = [
    result.grid.beta_deg[i],
    result.grid.steer_deg[j],
    result.points.ay_mps2[i][j] / g,
    result.points.yaw_moment_Nm[i][j],
    result.points.roll_deg?.[i]?.[j] ?? null,
    result.points.throttle?.[i]?.[j] ?? null,
  ];
  for (const [key] of WHEEL_QUANTITIES) {
    const values = result.wheels?.[key]?.[i]?.[j] ?? [null, null, null, null];
    row.push(...values);
  }
  return row;
}

function hoverTemplate(label) {
  const lines = [
    `<b>${label}</b>`,
    "β %{customdata[0]:.2f} deg, δ %{customdata[1]:.2f} deg",
    "ay %{customdata[2]:.3f} g, N %{customdata[3]:.0f} N·m",
    "roll %{customdata[4]:.2f} deg, u %{customdata[5]:.3f}",
  ];
  let index = 6;
  for (const [, symbol, unit] of WHEEL_QUANTITIES) {
    const format = unit === "N" ? ":.0f" : ":.3f";
    const cells = WHEELS.map((wheel, w) => `${wheel} %{customdata[${index + w}]${format}}`);
    lines.push(`${symbol}${unit ? ` [${unit}]` : ""}: ${cells.join("  ")}`);
    index += WHEELS.length;
  }
  return `${lines.join("<br>")}<extra></extra>`;
}

function escapeForPlotly(text) {
  // Plotly renders a small HTML subset in names and templates; user text must stay text.
  return String(text).replace(/[&<>"']/g, (c) => `&#${c.charCodeAt(0)};`);
}

/**
 * Traces of one YMD: iso-β and iso-steer lines, trim line, metric markers.
 * @param {Object} result YMD result JSON.
 * @param {Object} options `label`, `setup` (for C_N), `yAxis` ("cn"|"n"), `color` (one colour
 *   for every line of this result, for comparisons), `legendgroup`.
 * @returns {{traces: Object[], usesCoefficient: boolean}}
 */
export function ymdTraces(result, options = {}) {
  const g = STANDARD_GRAVITY_MPS2;
  const label = escapeForPlotly(options.label ?? result.setup?.name ?? "YMD");
  const coefficient = options.yAxis === "n" ? null : yawMomentCoefficient(result, options.setup ?? null);
  const yGrid = coefficient ?? result.points.yaw_moment_Nm;
  const { beta_deg: betas, steer_deg: steers } = result.grid;
  const ay = result.points.ay_mps2;
  const columns = hoverColumns();
  const template = hoverTemplate(label);
  const group = options.legendgroup ?? label;
  const traces = [];

  const line = (indices, name, style) => {
    const x = [];
    const y = [];
    const customdata = [];
    for (const [i, j] of indices) {
      if (!converged(result, i, j) || ay[i][j] === null) {
        x.push(null);
        y.push(null);
        customdata.push(null);
        continue;
      }
      x.push(ay[i][j] / g);
      y.push(yGrid[i][j]);
      customdata.push(pointState(result, i, j));
    }
    return {
      type: "scatter",
      mode: "lines+markers",
      name,
      x,
      y,
      customdata,
      hovertemplate: template,
      meta: { columns },
      line: style,
      marker: { size: 4, color: style.color },
      legendgroup: group,
      connectgaps: false,
    };
  };

  betas.forEach((beta, i) => {
    const color = options.color ?? `hsl(215, 70%, ${30 + (40 * i) / Math.max(1, betas.length - 1)}%)`;
    const trace = line(steers.map((_, j) => [i, j]), `${label} β = ${fmt(beta, 3)}°`, { color, width: 1.5 });
    trace.showlegend = !options.color || i === 0;
    if (options.color && i === 0) trace.name = `${label} (iso-β solid, iso-δ dashed)`;
    traces.push(trace);
  });
  const racks = Array.isArray(result.grid.rack_mm) ? result.grid.rack_mm : null;
  steers.forEach((steer, j) => {
    const color = options.color ?? `hsl(5, 70%, ${30 + (40 * j) / Math.max(1, steers.length - 1)}%)`;
    const name = racks ? `${label} rack ${fmt(racks[j], 3)} mm (δ = ${fmt(steer, 3)}°)` : `${label} δ = ${fmt(steer, 3)}°`;
    const trace = line(betas.map((_, i) => [i, j]), name, { color, width: 1.5, dash: "dash" });
    trace.showlegend = !options.color;
    traces.push(trace);
  });

  const notConverged = { x: [], y: [], text: [] };
  betas.forEach((beta, i) =>
    steers.forEach((steer, j) => {
      if (converged(result, i, j) || ay[i]?.[j] === null || !Number.isFinite(ay[i]?.[j])) return;
      notConverged.x.push(ay[i][j] / g);
      notConverged.y.push(yGrid[i][j]);
      notConverged.text.push(`not converged: β ${beta}°, δ ${steer}°`);
    }),
  );
  if (notConverged.x.length) {
    traces.push({
      type: "scatter",
      mode: "markers",
      name: `${label} not converged (${notConverged.x.length})`,
      ...notConverged,
      hoverinfo: "text",
      marker: { symbol: "x", size: 6, color: "#999" },
      visible: "legendonly",
      legendgroup: group,
    });
  }

  const trim = trimLine(result);
  if (trim.ay_mps2.length) {
    const order = trim.ay_mps2.map((_, k) => k).sort((a, b) => trim.ay_mps2[a] - trim.ay_mps2[b]);
    traces.push({
      type: "scatter",
      mode: "lines+markers",
      name: `${label} trim line (N = 0)`,
      x: order.map((k) => trim.ay_mps2[k] / g),
      y: order.map(() => 0),
      customdata: order.map((k) => [trim.steer_deg[k], trim.beta_deg[k]]),
      meta: { columns: ["steer_deg", "beta_deg"] },
      hovertemplate: `${label} trim: δ %{customdata[0]:.2f} deg, β %{customdata[1]:.2f} deg, ay %{x:.3f} g<extra></extra>`,
      line: { color: options.color ?? "#111", width: 4 },
      marker: { size: 7, symbol: "diamond", color: options.color ?? "#111" },
      legendgroup: group,
    });
  }

  const metrics = result.metrics ?? {};
  if (typeof metrics.max_trim_ay_mps2 === "number") {
    traces.push({
      type: "scatter",
      mode: "markers+text",
      name: `${label} max trimmed ay`,
      x: [metrics.max_trim_ay_mps2 / g],
      y: [0],
      text: [`max trim ${fmt(metrics.max_trim_ay_mps2 / g, 3)} g`],
      textposition: "top center",
      hovertemplate: `${label} max trimmed ay %{x:.3f} g<extra></extra>`,
      marker: { size: 13, symbol: "star", color: options.color ?? "#e69f00", line: { color: "#000", width: 1 } },
      legendgroup: group,
    });
  }
  if (typeof metrics.max_ay_mps2 === "number" && typeof metrics.limit_yaw_moment_Nm === "number") {
    const mass = options.setup?.mass?.total_kg;
    const wheelbase = options.setup?.geometry?.wheelbase_m;
    const yLimit = coefficient
      ? metrics.limit_yaw_moment_Nm / (mass * g * wheelbase)
      : metrics.limit_yaw_moment_Nm;
    if (Number.isFinite(yLimit)) {
      traces.push({
        type: "scatter",
        mode: "markers+text",
        name: `${label} limit (max ay)`,
        x: [metrics.max_ay_mps2 / g],
        y: [yLimit],
        text: [`limit N ${fmt(metrics.limit_yaw_moment_Nm, 4)} N·m`],
        textposition: "bottom center",
        hovertemplate: `${label} limit: ay %{x:.3f} g, N ${fmt(metrics.limit_yaw_moment_Nm, 4)} N·m<extra></extra>`,
        marker: { size: 11, symbol: "triangle-up", color: options.color ?? "#009e73", line: { color: "#000", width: 1 } },
        legendgroup: group,
      });
    }
  }
  return { traces, usesCoefficient: coefficient !== null };
}

/** Layout of a YMD plot; `annotation` lines are written in the upper-left corner. */
export function ymdLayout(usesCoefficient, annotationLines = [], title = "") {
  return {
    title: title ? { text: escapeForPlotly(title) } : undefined,
    xaxis: { title: { text: "ay [g]" }, zeroline: true, zerolinewidth: 2 },
    yaxis: { title: { text: usesCoefficient ? "C_N = N / (m·g·L) [-]" : "N [N·m]" }, zeroline: true, zerolinewidth: 2 },
    hovermode: "closest",
    legend: { orientation: "v", font: { size: 10 } },
    annotations: annotationLines.length
      ? [
          {
            xref: "paper",
            yref: "paper",
            x: 0.01,
            y: 0.99,
            xanchor: "left",
            yanchor: "top",
            align: "left",
            showarrow: false,
            bgcolor: "rgba(255,255,255,0.85)",
            bordercolor: "#888",
            borderwidth: 1,
            font: { size: 11 },
            text: annotationLines.map(escapeForPlotly).join("<br>"),
          },
        ]
      : [],
  };
}

/** A complete single-result YMD figure with the metrics annotated. */
export function ymdFigure(result, options = {}) {
  const { traces, usesCoefficient } = ymdTraces(result, options);
  const speedKph = result.grid?.speed_mps !== undefined ? result.grid.speed_mps * 3.6 : null;
  const header = speedKph !== null ? [`V = ${fmt(speedKph, 4)} km/h`] : [];
  return { data: traces, layout: ymdLayout(usesCoefficient, [...header, ...metricLines(result.metrics)]) };
}

export { escapeForPlotly };
