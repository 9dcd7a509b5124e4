// Yaw moment diagram (Milliken Moment Method) figures from a YMD result (SPEC §6, §7).

import { escapeForPlotly } from "../dom.js";
import { metricLines } from "../metrics.js";
import { STANDARD_GRAVITY_MPS2, fmt, inG, kph } from "../units.js";

const WHEELS = ["FL", "FR", "RL", "RR"];
const WHEEL_QUANTITIES = [
  ["fz_N", "Fz", "N"],
  ["alpha_deg", "α", "deg"],
  ["kappa", "κ", ""],
];

// Converged points the solver flags (SPEC §7 `points`): drawn on the plot, not only counted.
export const POINT_FLAGS = [
  ["tyre_warning", "tyre data outside its valid range", "circle-open", "#b00020"],
  ["wheel_lift", "a wheel lifted", "diamond-open", "#6a3d9a"],
  ["table_clamped", "a table read outside its range", "square-open", "#8c6d00"],
];

/**
 * Yaw moment coefficient grid C_N = N / (m·g·L), or null when it cannot be formed.
 * @param {Object} result YMD result JSON.
 * @param {Object|null} setup the setup JSON (mass.total_kg, geometry.wheelbase_m), if known.
 */
export function yawMomentCoefficient(result, setup) {
  const points = result.points ?? {};
  if (Array.isArray(points.yaw_moment_coefficient)) return points.yaw_moment_coefficient;
  const scale = coefficientScale(setup);
  if (scale === null) return null;
  return points.yaw_moment_Nm.map((row) => row.map((n) => (n === null ? null : n * scale)));
}

function coefficientScale(setup) {
  const mass = setup?.mass?.total_kg;
  const wheelbase = setup?.geometry?.wheelbase_m;
  return mass > 0 && wheelbase > 0 ? 1 / (mass * STANDARD_GRAVITY_MPS2 * wheelbase) : null;
}

function converged(result, i, j) {
  const flags = result.points?.converged;
  return !flags || Boolean(flags[i]?.[j]);
}

/**
 * The trim line (N = 0, one point per steer angle), as the service computes it
 * (`metrics.trim_line`, SPEC §6); empty when the result has none.
 * @returns {{steer_deg: number[], beta_deg: number[], ay_mps2: number[]}}
 */
export function trimLine(result) {
  const given = result.metrics?.trim_line;
  if (given && Array.isArray(given.ay_mps2)) return given;
  return { steer_deg: [], beta_deg: [], ay_mps2: [] };
}

function hoverColumns() {
  const columns = ["beta_deg", "steer_deg", "ay_g", "yaw_moment_Nm", "roll_deg", "throttle"];
  for (const [key] of WHEEL_QUANTITIES) for (const wheel of WHEELS) columns.push(`${key}_${wheel}`);
  return columns;
}

function pointState(result, i, j) {
  const row = [
    result.grid.beta_deg[i],
    result.grid.steer_deg[j],
    inG(result.points.ay_mps2[i][j]),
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

/**
 * Where the limit is: the region around the maximum ay and the maximum trimmed ay on the
 * left-turn side, in plot units (ay [g] across, C_N or N up), for a "zoom to the limit" preset.
 * @returns {{x: number[], y: number[]}|null}
 */
export function limitRegion(result, { setup = null, yAxis = "cn" } = {}) {
  const coefficient = yAxis === "n" ? null : yawMomentCoefficient(result, setup);
  const yGrid = coefficient ?? result.points.yaw_moment_Nm;
  const ay = result.points.ay_mps2;
  const metrics = result.metrics ?? {};
  const top = Math.max(metrics.max_ay_mps2 ?? -Infinity, metrics.max_trim_ay_mps2 ?? -Infinity);
  if (!Number.isFinite(top) || top <= 0) return null;
  // Points within the outer 30 % of the car's lateral reach.
  const low = 0.7 * top;
  const ys = [];
  ay.forEach((row, i) =>
    row.forEach((a, j) => {
      if (a !== null && a >= low && converged(result, i, j) && yGrid[i][j] !== null) ys.push(yGrid[i][j]);
    }),
  );
  ys.push(0);
  const yLow = Math.min(...ys);
  const yHigh = Math.max(...ys);
  const pad = 0.08 * (yHigh - yLow || Math.abs(yHigh) || 1);
  return { x: [inG(low), inG(1.04 * top)], y: [yLow - pad, yHigh + pad] };
}

/** The union of several regions (null entries skipped). */
export function unionRegion(regions) {
  const given = regions.filter(Boolean);
  if (!given.length) return null;
  return {
    x: [Math.min(...given.map((r) => r.x[0])), Math.max(...given.map((r) => r.x[1]))],
    y: [Math.min(...given.map((r) => r.y[0])), Math.max(...given.map((r) => r.y[1]))],
  };
}

/**
 * Traces of one YMD: iso-β and iso-steer lines, trim line, metric markers, flagged points.
 * @param {Object} result YMD result JSON.
 * @param {Object} options `label`, `setup` (for C_N), `yAxis` ("cn"|"n"); for comparisons
 *   `color` (one colour for all lines of this result), `legendgroup`, `compare` (transparent
 *   lines, one legend group per setup, no printed labels), `lineLabels` (β/δ values at the
 *   line ends; default on outside comparisons), `width`.
 * @returns {{traces: Object[], usesCoefficient: boolean}}
 */
export function ymdTraces(result, options = {}) {
  const rawLabel = options.label ?? result.setup?.name ?? "YMD";
  const label = escapeForPlotly(rawLabel);
  const compare = Boolean(options.compare);
  const coefficient = options.yAxis === "n" ? null : yawMomentCoefficient(result, options.setup ?? null);
  const yGrid = coefficient ?? result.points.yaw_moment_Nm;
  const { beta_deg: betas, steer_deg: steers } = result.grid;
  const ay = result.points.ay_mps2;
  const columns = hoverColumns();
  const template = hoverTemplate(label);
  const group = options.legendgroup ?? label;
  const width = options.width ?? 1.5;
  const opacity = compare ? 0.6 : 1;
  const traces = [];
  // In a comparison the group title carries the setup's name once; entries stay short.
  const entry = (text) => (compare ? text : `${label} ${text}`);
  const grouped = (trace) => {
    trace.legendgroup = group;
    if (compare) trace.legendgrouptitle = { text: label };
    return trace;
  };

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
      x.push(inG(ay[i][j]));
      y.push(yGrid[i][j]);
      customdata.push(pointState(result, i, j));
    }
    return grouped({
      type: "scatter",
      mode: "lines+markers",
      name,
      x,
      y,
      customdata,
      hovertemplate: template,
      meta: { columns, label: rawLabel },
      line: style,
      marker: { size: 4, color: style.color },
      opacity,
      connectgaps: false,
    });
  };

  betas.forEach((beta, i) => {
    const color = options.color ?? `hsl(215, 70%, ${30 + (40 * i) / Math.max(1, betas.length - 1)}%)`;
    const trace = line(steers.map((_, j) => [i, j]), `${label} β = ${fmt(beta, 3)}°`, { color, width });
    trace.meta.label = `${rawLabel} β = ${fmt(beta, 3)}°`;
    trace.showlegend = !options.color || i === 0;
    if (options.color && i === 0) trace.name = compare ? "iso-β solid, iso-δ dashed" : `${label} (iso-β solid, iso-δ dashed)`;
    traces.push(trace);
  });
  const racks = Array.isArray(result.grid.rack_mm) ? result.grid.rack_mm : null;
  steers.forEach((steer, j) => {
    const color = options.color ?? `hsl(5, 70%, ${30 + (40 * j) / Math.max(1, steers.length - 1)}%)`;
    const name = racks ? `${label} rack ${fmt(racks[j], 3)} mm (δ = ${fmt(steer, 3)}°)` : `${label} δ = ${fmt(steer, 3)}°`;
    const trace = line(betas.map((_, i) => [i, j]), name, { color, width, dash: "dash" });
    // Every grid point is already a row of its iso-β line: the CSV lists each point once.
    trace.meta.csv = false;
    trace.showlegend = !options.color;
    traces.push(trace);
  });

  if (options.lineLabels ?? !compare) traces.push(lineEndLabels(result, yGrid, betas, steers, racks, options.color, group));

  const notConverged = { x: [], y: [], text: [] };
  betas.forEach((beta, i) =>
    steers.forEach((steer, j) => {
      if (converged(result, i, j) || ay[i]?.[j] === null || !Number.isFinite(ay[i]?.[j])) return;
      notConverged.x.push(inG(ay[i][j]));
      notConverged.y.push(yGrid[i][j]);
      notConverged.text.push(`not converged: β ${beta}°, δ ${steer}°`);
    }),
  );
  if (notConverged.x.length) {
    traces.push(
      grouped({
        type: "scatter",
        mode: "markers",
        name: entry(`not converged (${notConverged.x.length})`),
        ...notConverged,
        hoverinfo: "text",
        marker: { symbol: "x", size: 6, color: "#999" },
        visible: "legendonly",
      }),
    );
  }
  traces.push(...flaggedTraces(result, yGrid, entry, grouped));

  const trim = trimLine(result);
  if (trim.ay_mps2.length) {
    const order = trim.ay_mps2.map((_, k) => k).sort((a, b) => trim.ay_mps2[a] - trim.ay_mps2[b]);
    traces.push(
      grouped({
        type: "scatter",
        mode: "lines+markers",
        name: entry("trim line (N = 0)"),
        x: order.map((k) => inG(trim.ay_mps2[k])),
        y: order.map(() => 0),
        customdata: order.map((k) => [trim.steer_deg[k], trim.beta_deg[k]]),
        meta: { columns: ["steer_deg", "beta_deg"], label: `${rawLabel} trim line (N = 0)` },
        hovertemplate: `${label} trim: δ %{customdata[0]:.2f} deg, β %{customdata[1]:.2f} deg, ay %{x:.3f} g<extra></extra>`,
        line: { color: options.color ?? "#111", width: compare ? 3 : 4 },
        marker: { size: 7, symbol: "diamond", color: options.color ?? "#111" },
      }),
    );
  }

  const metrics = result.metrics ?? {};
  if (typeof metrics.max_trim_ay_mps2 === "number") {
    traces.push(
      grouped({
        type: "scatter",
        // Printed values of several setups would land on top of each other: hover only.
        mode: compare ? "markers" : "markers+text",
        name: entry("max trimmed ay"),
        x: [inG(metrics.max_trim_ay_mps2)],
        y: [0],
        text: [`max trim ${fmt(inG(metrics.max_trim_ay_mps2), 3)} g`],
        textposition: "top center",
        meta: { label: `${rawLabel} max trimmed ay` },
        hovertemplate: `${label} max trimmed ay %{x:.3f} g<extra></extra>`,
        marker: { size: 13, symbol: "star", color: options.color ?? "#e69f00", line: { color: "#000", width: 1 } },
      }),
    );
  }
  if (typeof metrics.max_ay_mps2 === "number" && typeof metrics.limit_yaw_moment_Nm === "number") {
    const scale = coefficientScale(options.setup);
    const yLimit = coefficient ? metrics.limit_yaw_moment_Nm * (scale ?? NaN) : metrics.limit_yaw_moment_Nm;
    if (Number.isFinite(yLimit)) {
      traces.push(
        grouped({
          type: "scatter",
          mode: compare ? "markers" : "markers+text",
          name: entry("limit (max ay)"),
          x: [inG(metrics.max_ay_mps2)],
          y: [yLimit],
          text: [`limit N ${fmt(metrics.limit_yaw_moment_Nm, 4)} N·m`],
          textposition: "bottom center",
          meta: { label: `${rawLabel} limit (max ay)` },
          hovertemplate: `${label} limit: ay %{x:.3f} g, N ${fmt(metrics.limit_yaw_moment_Nm, 4)} N·m<extra></extra>`,
          marker: { size: 11, symbol: "triangle-up", color: options.color ?? "#009e73", line: { color: "#000", width: 1 } },
        }),
      );
    }
  }
  return { traces, usesCoefficient: coefficient !== null };
}

/** "β 4°" at the last converged point of each iso-β line, "δ 2°" at each iso-δ line's end. */
function lineEndLabels(result, yGrid, betas, steers, racks, color, group) {
  const ay = result.points.ay_mps2;
  const x = [];
  const y = [];
  const text = [];
  const colors = [];
  const last = (indices) => [...indices].reverse().find(([i, j]) => converged(result, i, j) && ay[i][j] !== null);
  betas.forEach((beta, i) => {
    const end = last(steers.map((_, j) => [i, j]));
    if (!end) return;
    x.push(inG(ay[end[0]][end[1]]));
    y.push(yGrid[end[0]][end[1]]);
    text.push(`β ${fmt(beta, 3)}°`);
    colors.push(color ?? "hsl(215, 70%, 35%)");
  });
  steers.forEach((steer, j) => {
    const end = last(betas.map((_, i) => [i, j]));
    if (!end) return;
    x.push(inG(ay[end[0]][end[1]]));
    y.push(yGrid[end[0]][end[1]]);
    text.push(racks ? `rack ${fmt(racks[j], 3)} mm` : `δ ${fmt(steer, 3)}°`);
    colors.push(color ?? "hsl(5, 70%, 38%)");
  });
  return {
    type: "scatter",
    mode: "text",
    name: "line labels (β, δ)",
    x,
    y,
    text,
    textposition: "middle right",
    textfont: { size: 10, color: colors },
    hoverinfo: "skip",
    showlegend: false,
    legendgroup: group,
    meta: { csv: false },
    cliponaxis: false,
  };
}

/** A marker trace per solver flag, over the converged points that carry it. */
function flaggedTraces(result, yGrid, entry, grouped) {
  const ay = result.points.ay_mps2;
  const traces = [];
  for (const [key, text, symbol, color] of POINT_FLAGS) {
    const flags = result.points?.[key];
    if (!Array.isArray(flags)) continue;
    const x = [];
    const y = [];
    const customdata = [];
    flags.forEach((row, i) =>
      row.forEach((flag, j) => {
        if (!flag || !converged(result, i, j) || ay[i][j] === null) return;
        x.push(inG(ay[i][j]));
        y.push(yGrid[i][j]);
        customdata.push([result.grid.beta_deg[i], result.grid.steer_deg[j]]);
      }),
    );
    if (!x.length) continue;
    traces.push(
      grouped({
        type: "scatter",
        mode: "markers",
        name: entry(`${text} (${x.length})`),
        x,
        y,
        customdata,
        meta: { columns: ["beta_deg", "steer_deg"], label: text, flag: key },
        hovertemplate: `${text}: β %{customdata[0]:.2f} deg, δ %{customdata[1]:.2f} deg<extra></extra>`,
        marker: { symbol, size: 9, color, line: { width: 1.5, color } },
      }),
    );
  }
  return traces;
}

/** Layout of a YMD plot; `annotation` lines are written in the upper-left corner. */
export function ymdLayout(usesCoefficient, annotationLines = [], title = "") {
  return {
    title: title ? { text: escapeForPlotly(title) } : undefined,
    xaxis: { title: { text: "ay [g]" }, zeroline: true, zerolinewidth: 2 },
    yaxis: { title: { text: usesCoefficient ? "C_N = N / (m·g·L) [-]" : "N [N·m]" }, zeroline: true, zerolinewidth: 2 },
    hovermode: "closest",
    legend: { orientation: "v", font: { size: 10 }, groupclick: "togglegroup" },
    meta: { csv: { x: "ay_g", y: usesCoefficient ? "yaw_moment_coefficient" : "yaw_moment_Nm" } },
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
  const speedKph = result.grid?.speed_mps !== undefined ? kph(result.grid.speed_mps) : null;
  const header = speedKph !== null ? [`V = ${fmt(speedKph, 4)} km/h`] : [];
  return { data: traces, layout: ymdLayout(usesCoefficient, [...header, ...metricLines(result.metrics)]) };
}

export { escapeForPlotly };
