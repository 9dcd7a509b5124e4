// g-g and g-g-V envelope figures and the measured-data overlay (SPEC §6). The driver usage of a
// measured log is computed by the service (`POST /api/telemetry/usage`, cornerlab.telemetry);
// this module only draws it.

import { escapeForPlotly } from "../dom.js";
import { DEG_PER_RAD, fmt, inG, kph } from "../units.js";

const LIMIT_SYMBOLS = ["circle", "square", "diamond", "triangle-up", "cross", "x", "star", "hexagon"];

/** A colour per speed from slow (blue) to fast (red). */
export function speedColor(index, count) {
  const hue = 230 - (210 * index) / Math.max(1, count - 1);
  return `hsl(${hue}, 75%, 42%)`;
}

// Close the loop: an envelope is one closed curve from full braking round to full drive.
const closed = (values) => (values.length > 2 ? [...values, values[0]] : values);

/**
 * 2-D overlay of the envelopes of one g-g result: ay [g] across, ax [g] up.
 * @param {Object} result g-g result JSON (`envelopes`).
 * @param {Object} options `label`, `color` (one colour for all speeds, for comparisons),
 *   `dash`, `legendgroup`, `showLimits` (markers per limit type, default true), `compare`
 *   (transparent lines, the setup's name as the legend group title).
 */
export function ggTraces(result, options = {}) {
  const rawLabel = options.label ?? result.setup?.name ?? "g-g";
  const label = escapeForPlotly(rawLabel);
  const envelopes = result.envelopes ?? [];
  const traces = [];
  envelopes.forEach((envelope, k) => {
    const color = options.color ?? speedColor(k, envelopes.length);
    const speed = `${fmt(kph(envelope.speed_mps), 4)} km/h`;
    const x = closed(envelope.ay_mps2.map(inG));
    const y = closed(envelope.ax_mps2.map(inG));
    const state = closed(
      envelope.ay_mps2.map((_, i) => [kph(envelope.speed_mps), envelope.limit?.[i] ?? "", (envelope.limit_axle ?? envelope.axle)?.[i] ?? ""]),
    );
    traces.push({
      type: "scatter",
      // Markers keep points visible whose neighbours have no trimmed solution (gaps).
      mode: "lines+markers",
      marker: { size: 4, color },
      name: options.compare ? speed : `${label} ${speed}`,
      x,
      y,
      customdata: state,
      meta: { columns: ["speed_kph", "limit", "limiting_axle"], label: `${rawLabel} ${speed}` },
      hovertemplate: `${label} %{customdata[0]:.0f} km/h<br>ay %{x:.3f} g, ax %{y:.3f} g<br>limit: %{customdata[1]} %{customdata[2]}<extra></extra>`,
      line: { color, width: 2, dash: options.dash ?? "solid" },
      opacity: options.compare ? 0.7 : 1,
      legendgroup: options.legendgroup ?? label,
      legendgrouptitle: options.compare ? { text: label } : undefined,
    });
  });
  if (options.showLimits === false) return traces;
  const limitTypes = [...new Set(envelopes.flatMap((e) => e.limit ?? []).filter((v) => v !== null && v !== undefined))];
  limitTypes.forEach((limitType, t) => {
    const x = [];
    const y = [];
    const colors = [];
    const customdata = [];
    envelopes.forEach((envelope, k) => {
      (envelope.limit ?? []).forEach((value, i) => {
        if (value !== limitType || envelope.ay_mps2[i] === null) return;
        x.push(inG(envelope.ay_mps2[i]));
        y.push(inG(envelope.ax_mps2[i]));
        colors.push(options.color ?? speedColor(k, envelopes.length));
        customdata.push([kph(envelope.speed_mps), String(limitType), (envelope.limit_axle ?? envelope.axle)?.[i] ?? ""]);
      });
    });
    traces.push({
      type: "scatter",
      mode: "markers",
      name: `${label} limit: ${escapeForPlotly(limitType)}`,
      x,
      y,
      customdata,
      // The same points as the envelope lines: listed once in the CSV, with their limit.
      meta: { columns: ["speed_kph", "limit", "limiting_axle"], csv: false },
      hovertemplate: `%{customdata[0]:.0f} km/h, limit %{customdata[1]} %{customdata[2]}<br>ay %{x:.3f} g, ax %{y:.3f} g<extra></extra>`,
      marker: { symbol: LIMIT_SYMBOLS[t % LIMIT_SYMBOLS.length], size: 7, color: colors, line: { color: "#222", width: 0.5 } },
      legendgroup: `limit-${limitType}`,
    });
  });
  return traces;
}

/**
 * Axis ranges that fit the data with a margin. With equal scales (ax and ay in g), plotly would
 * otherwise widen the ay range to fill the plot's width (issue 15: −4..4 g for ±1.3 g of data);
 * `constrain: "domain"` shrinks the plot area instead.
 */
export function ggRanges(traces) {
  const xs = traces.flatMap((t) => t.x ?? []).filter((v) => typeof v === "number" && Number.isFinite(v));
  const ys = traces.flatMap((t) => t.y ?? []).filter((v) => typeof v === "number" && Number.isFinite(v));
  if (!xs.length || !ys.length) return {};
  const pad = (lo, hi) => {
    const margin = 0.06 * Math.max(hi - lo, 0.1);
    return [lo - margin, hi + margin];
  };
  return { x: pad(Math.min(0, ...xs), Math.max(0, ...xs)), y: pad(Math.min(0, ...ys), Math.max(0, ...ys)) };
}

export function ggLayout(title = "", traces = null) {
  const ranges = traces ? ggRanges(traces) : {};
  return {
    title: title ? { text: escapeForPlotly(title) } : undefined,
    xaxis: { title: { text: "ay [g]" }, zeroline: true, scaleanchor: "y", scaleratio: 1, constrain: "domain", range: ranges.x },
    yaxis: { title: { text: "ax [g]" }, zeroline: true, constrain: "domain", range: ranges.y },
    hovermode: "closest",
    meta: { csv: { x: "ay_g", y: "ax_g" } },
    // Below the plot, so a usage colour bar on the right never covers it.
    legend: { font: { size: 10 }, orientation: "h", y: -0.15, groupclick: "togglegroup" },
  };
}

/**
 * 3-D g-g-V figure: each envelope as a line at its speed, and a surface through them when all
 * envelopes have the same number of points (the solver samples the same ax levels per speed).
 */
export function ggvFigure(result, options = {}) {
  const envelopes = result.envelopes ?? [];
  const inGClosed = (values) => closed(values.map(inG));
  const data = envelopes.map((envelope, k) => ({
    type: "scatter3d",
    mode: "lines",
    name: `${fmt(kph(envelope.speed_mps), 4)} km/h`,
    x: inGClosed(envelope.ay_mps2),
    y: inGClosed(envelope.ax_mps2),
    z: closed(envelope.ay_mps2.map(() => kph(envelope.speed_mps))),
    line: { color: options.color ?? speedColor(k, envelopes.length), width: 5 },
    meta: { csv: false },
  }));
  const lengths = new Set(envelopes.map((e) => e.ay_mps2.length));
  if (envelopes.length >= 2 && lengths.size === 1) {
    const speedsKph = envelopes.map((e) => closed(e.ay_mps2.map(() => kph(e.speed_mps))));
    data.push({
      type: "surface",
      name: "g-g-V surface",
      x: envelopes.map((e) => inGClosed(e.ay_mps2)),
      y: envelopes.map((e) => inGClosed(e.ax_mps2)),
      z: speedsKph,
      surfacecolor: speedsKph,
      opacity: 0.6,
      showscale: false,
      colorscale: "Viridis",
    });
  } else {
    for (const trace of data) trace.meta.csv = true;
  }
  return {
    data,
    layout: {
      scene: {
        xaxis: { title: { text: "ay [g]" } },
        yaxis: { title: { text: "ax [g]" } },
        zaxis: { title: { text: "V [km/h]" } },
      },
      meta: { csv: { x: "ay_g", y: "ax_g", z: "speed_kph" } },
      margin: { l: 0, r: 0, t: 30, b: 0 },
    },
  };
}

/** Largest distance from the origin to the closed polygon (x, y) along direction θ (null if none). */
export function rayRadius(xs, ys, theta) {
  const dx = Math.cos(theta);
  const dy = Math.sin(theta);
  let best = null;
  const n = xs.length;
  for (let i = 0; i < n; i += 1) {
    const x0 = xs[i];
    const y0 = ys[i];
    const x1 = xs[(i + 1) % n];
    const y1 = ys[(i + 1) % n];
    if ([x0, y0, x1, y1].some((v) => v === null || !Number.isFinite(v))) continue;
    const ex = x1 - x0;
    const ey = y1 - y0;
    const det = ex * dy - ey * dx;
    if (Math.abs(det) < 1e-12) continue;
    // Solve t·d = p0 + s·e for t (ray length) and s (position on the edge).
    const t = (ex * y0 - ey * x0) / det;
    const s = (dx * y0 - dy * x0) / det;
    if (t > 0 && s >= -1e-9 && s <= 1 + 1e-9 && (best === null || t > best)) best = t;
  }
  return best;
}

/**
 * The difference of two g-g envelopes at one speed: the radius of `other` less the radius of
 * `reference` in each direction θ of the (ay, ax) plane, θ = atan2(ax, ay) from −90° (pure
 * braking) through 0° (pure cornering, left) to +90° (pure drive); right turns too when both
 * envelopes cover them.
 * @returns {{theta_deg: number[], delta_g: (number|null)[]}}
 */
export function envelopeDifference(reference, other, stepDeg = 5) {
  const left = (e) => e.ay_mps2.every((a) => a === null || a >= -1e-9);
  const halfOnly = left(reference) || left(other);
  const polygon = (e) => {
    let xs = e.ay_mps2;
    let ys = e.ax_mps2;
    if (left(e)) {
      // Close a left-turn-only envelope along the ax axis, so each ray meets an edge.
      xs = [0, ...xs, 0];
      ys = [ys[0], ...ys, ys[ys.length - 1]];
    }
    return [xs, ys];
  };
  const [rx, ry] = polygon(reference);
  const [ox, oy] = polygon(other);
  const thetaDeg = [];
  const delta = [];
  const [first, last] = halfOnly ? [-90, 90] : [-180, 180];
  for (let deg = first; deg <= last; deg += stepDeg) {
    const theta = deg / DEG_PER_RAD;
    const r0 = rayRadius(rx, ry, theta);
    const r1 = rayRadius(ox, oy, theta);
    thetaDeg.push(deg);
    delta.push(r0 === null || r1 === null ? null : inG(r1 - r0));
  }
  return { theta_deg: thetaDeg, delta_g: delta };
}

/**
 * The measured overlay trace, coloured by usage of the envelope.
 * @param {{ax_mps2: number[], ay_mps2: number[], speed_mps: number[]}} measured samples (SI).
 * @param {(number|null)[]} usage per sample, as a fraction (1 = on the envelope).
 */
export function measuredTrace(measured, usage) {
  return {
    type: "scatter",
    mode: "markers",
    name: "measured",
    x: measured.ay_mps2.map(inG),
    y: measured.ax_mps2.map(inG),
    customdata: measured.speed_mps.map((v, k) => [kph(v), usage[k] === null ? null : 100 * usage[k]]),
    meta: { columns: ["speed_kph", "usage_percent"] },
    hovertemplate: "measured %{customdata[0]:.0f} km/h<br>ay %{x:.3f} g, ax %{y:.3f} g<br>usage %{customdata[1]:.0f} %<extra></extra>",
    marker: {
      size: 5,
      color: usage.map((u) => (u === null ? 0 : 100 * u)),
      colorscale: "YlOrRd",
      // Plotly's YlOrRd runs dark to light; reversed, high usage is red.
      reversescale: true,
      cmin: 0,
      cmax: 100,
      colorbar: { title: { text: "usage [%]" }, x: 1.02 },
      opacity: 0.7,
    },
  };
}
