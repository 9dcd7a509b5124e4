// Lap figures (SPEC §8): channels against distance, the track map coloured by speed or by what
// limits the car, the car's state along the lap, a measured lap with its delta time, and the
// comparison of laps (delta time, Δ speed) against a reference.

import { escapeForPlotly } from "../dom.js";
import { fmt, inG, kph } from "../units.js";

// One colour per limit (Okabe–Ito), the same in every plot.
export const LIMIT_COLORS = {
  lateral: "#D55E00",
  drive: "#009E73",
  powertrain: "#0072B2",
  brakes: "#CC79A7",
  top_speed: "#E69F00",
};
const OTHER_LIMIT = "#777777";

/** Dotted vertical lines at the sector starts (after the first), labelled S2, S3, … */
export function sectorShapes(result) {
  const sectors = (result.sectors ?? []).filter((s) => s.start_m > 0);
  return {
    shapes: sectors.map((s) => ({ type: "line", xref: "x", yref: "paper", x0: s.start_m, x1: s.start_m, y0: 0, y1: 1, line: { color: "#888", width: 1, dash: "dot" } })),
    annotations: sectors.map((s) => ({ x: s.start_m, y: 1, xref: "x", yref: "paper", text: `S${s.index}`, showarrow: false, yanchor: "bottom", font: { size: 10, color: "#555" } })),
  };
}

const distanceAxis = { title: { text: "distance [m]" }, zeroline: false };

/**
 * Speed against distance, with the measured lap and the lap at the fitted grip factor when the
 * result has them.
 */
export function speedFigure(result, label = "simulated") {
  const c = result.channels;
  const data = [
    {
      type: "scatter",
      mode: "lines",
      name: escapeForPlotly(label),
      x: c.distance_m,
      y: c.speed_mps.map(kph),
      customdata: c.distance_m.map((_, n) => [c.time_s[n], c.limit[n], inG(c.ay_mps2[n]), inG(c.ax_mps2[n])]),
      meta: { columns: ["time_s", "limit", "ay_g", "ax_g"], label },
      hovertemplate: "%{x:.0f} m: %{y:.1f} km/h<br>t %{customdata[0]:.2f} s, limit %{customdata[1]}<br>ay %{customdata[2]:.2f} g, ax %{customdata[3]:.2f} g<extra></extra>",
      line: { color: "#0072B2", width: 2 },
    },
  ];
  const measured = result.measured;
  if (measured) {
    data.push({
      type: "scatter",
      mode: "lines",
      name: escapeForPlotly(`measured (${measured.source ?? "log"})`),
      x: c.distance_m,
      y: measured.speed_mps.map((v) => (v === null ? null : kph(v))),
      customdata: measured.time_s.map((t) => [t]),
      meta: { columns: ["time_s"], label: `measured (${measured.source ?? "log"})` },
      hovertemplate: "measured %{x:.0f} m: %{y:.1f} km/h, t %{customdata[0]:.2f} s<extra></extra>",
      line: { color: "#000000", width: 1.5 },
    });
    if (measured.fitted) {
      data.push({
        type: "scatter",
        mode: "lines",
        name: `simulated at grip factor ${fmt(measured.grip_factor, 4)}`,
        x: c.distance_m,
        y: measured.fitted.speed_mps.map((v) => (v === null ? null : kph(v))),
        hovertemplate: `grip ×${fmt(measured.grip_factor, 4)}: %{y:.1f} km/h at %{x:.0f} m<extra></extra>`,
        line: { color: "#E69F00", width: 1.5, dash: "dash" },
      });
    }
  }
  return {
    data,
    layout: {
      ...sectorShapes(result),
      xaxis: distanceAxis,
      yaxis: { title: { text: "speed [km/h]" } },
      hovermode: "x unified",
      legend: { orientation: "h", y: -0.2 },
      meta: { csv: { x: "distance_m", y: "speed_kph" } },
    },
  };
}

/** Tangential and lateral acceleration against distance [g]. */
export function accelerationFigure(result) {
  const c = result.channels;
  const trace = (key, name, color) => ({
    type: "scatter",
    mode: "lines",
    name,
    x: c.distance_m,
    y: c[key].map(inG),
    customdata: c.limit.map((limit) => [limit]),
    meta: { columns: ["limit"] },
    hovertemplate: `${name} %{y:.3f} g at %{x:.0f} m (limit %{customdata[0]})<extra></extra>`,
    line: { color, width: 1.5 },
  });
  return {
    data: [trace("ax_mps2", "ax (tangential)", "#009E73"), trace("ay_mps2", "ay (lateral, + left)", "#D55E00")],
    layout: {
      ...sectorShapes(result),
      xaxis: distanceAxis,
      yaxis: { title: { text: "acceleration [g]" }, zeroline: true },
      hovermode: "x unified",
      legend: { orientation: "h", y: -0.2 },
      meta: { csv: { x: "distance_m", y: "accel_g" } },
    },
  };
}

/** Measured − simulated time against distance, also against the lap at the fitted grip. */
export function measuredDeltaFigure(result) {
  const c = result.channels;
  const measured = result.measured;
  const data = [
    {
      type: "scatter",
      mode: "lines",
      name: "measured − simulated",
      x: c.distance_m,
      y: measured.delta_time_s,
      hovertemplate: "%{x:.0f} m: Δt %{y:+.3f} s<extra>measured − simulated</extra>",
      line: { color: "#000000", width: 1.5 },
    },
  ];
  if (measured.fitted) {
    data.push({
      type: "scatter",
      mode: "lines",
      name: `measured − simulated at grip factor ${fmt(measured.grip_factor, 4)}`,
      x: c.distance_m,
      y: measured.fitted.delta_time_s,
      hovertemplate: "%{x:.0f} m: Δt %{y:+.3f} s<extra>at the fitted grip</extra>",
      line: { color: "#E69F00", width: 1.5, dash: "dash" },
    });
  }
  return {
    data,
    layout: {
      ...sectorShapes(result),
      xaxis: distanceAxis,
      yaxis: { title: { text: "delta time Δt [s] (+: the measured lap is behind)" }, zeroline: true, zerolinewidth: 2 },
      hovermode: "x unified",
      legend: { orientation: "h", y: -0.2 },
      meta: { csv: { x: "distance_m", y: "delta_time_s" } },
    },
  };
}

/**
 * The track map (x_m, y_m of the channels), coloured by speed or by limit, equal scales; the
 * start and the sector starts marked.
 * @param {"speed"|"limit"} colourBy
 */
export function trackMapFigure(result, colourBy = "speed") {
  const c = result.channels;
  const x = c.x_m;
  const y = c.y_m;
  const closed = result.track?.closed !== false;
  const path = {
    type: "scatter",
    mode: "lines",
    name: "path",
    x: closed ? [...x, x[0]] : x,
    y: closed ? [...y, y[0]] : y,
    line: { color: "#bbbbbb", width: 6 },
    hoverinfo: "skip",
    showlegend: false,
    meta: { csv: false },
  };
  const hover = "%{customdata[0]:.0f} m: %{customdata[1]:.1f} km/h<br>limit %{customdata[2]}<extra></extra>";
  const custom = (n) => [c.distance_m[n], kph(c.speed_mps[n]), c.limit[n]];
  const columns = ["distance_m", "speed_kph", "limit"];
  const data = [path];
  if (colourBy === "limit") {
    const limits = [...new Set(c.limit)];
    for (const limit of limits) {
      const nodes = c.limit.map((l, n) => (l === limit ? n : -1)).filter((n) => n >= 0);
      data.push({
        type: "scatter",
        mode: "markers",
        name: escapeForPlotly(String(limit)),
        x: nodes.map((n) => x[n]),
        y: nodes.map((n) => y[n]),
        customdata: nodes.map(custom),
        meta: { columns },
        hovertemplate: hover,
        marker: { size: 7, color: LIMIT_COLORS[limit] ?? OTHER_LIMIT },
      });
    }
  } else {
    data.push({
      type: "scatter",
      mode: "markers",
      name: "speed",
      x,
      y,
      customdata: x.map((_, n) => custom(n)),
      meta: { columns },
      hovertemplate: hover,
      marker: { size: 7, color: c.speed_mps.map(kph), colorscale: "Viridis", colorbar: { title: { text: "km/h" } } },
      showlegend: false,
    });
  }
  const sectorNodes = (result.sectors ?? []).map((s) => {
    let best = 0;
    c.distance_m.forEach((d, n) => {
      if (Math.abs(d - s.start_m) < Math.abs(c.distance_m[best] - s.start_m)) best = n;
    });
    return [s.index, best];
  });
  data.push({
    type: "scatter",
    mode: "markers+text",
    name: "start and sectors",
    x: sectorNodes.map(([, n]) => x[n]),
    y: sectorNodes.map(([, n]) => y[n]),
    text: sectorNodes.map(([index]) => (index === 1 ? "start · S1" : `S${index}`)),
    textposition: "top right",
    marker: { symbol: "diamond", size: 11, color: "#000" },
    hovertemplate: "%{text}<extra></extra>",
    meta: { csv: false },
  });
  return {
    data,
    layout: {
      xaxis: { title: { text: "x [m]" }, zeroline: false, scaleanchor: "y", scaleratio: 1, constrain: "domain" },
      yaxis: { title: { text: "y [m]" }, zeroline: false, constrain: "domain" },
      hovermode: "closest",
      legend: { orientation: "h", y: -0.15 },
      meta: { csv: { x: "x_m", y: "y_m" } },
    },
  };
}

/** Body slip, steer and roll against distance (the trimmed car at each node). */
export function statesAnglesFigure(result) {
  const c = result.channels;
  const s = result.states;
  const trace = (key, name, color) => ({
    type: "scatter",
    mode: "lines",
    name,
    x: c.distance_m,
    y: s[key],
    hovertemplate: `${name} %{y:.2f} deg at %{x:.0f} m<extra></extra>`,
    line: { color, width: 1.5 },
    connectgaps: false,
  });
  return {
    data: [trace("beta_deg", "body slip β", "#0072B2"), trace("steer_deg", "steer δ", "#D55E00"), trace("roll_deg", "roll", "#009E73")],
    layout: {
      ...sectorShapes(result),
      xaxis: distanceAxis,
      yaxis: { title: { text: "angle [deg]" }, zeroline: true },
      hovermode: "x unified",
      legend: { orientation: "h", y: -0.2 },
      meta: { csv: { x: "distance_m", y: "angle_deg" } },
    },
  };
}

/** Throttle/brake command u (−1 full brake … +1 full throttle) against distance. */
export function statesThrottleFigure(result) {
  const c = result.channels;
  return {
    data: [
      {
        type: "scatter",
        mode: "lines",
        name: "throttle/brake u",
        x: c.distance_m,
        y: result.states.throttle,
        hovertemplate: "u %{y:.3f} at %{x:.0f} m<extra></extra>",
        line: { color: "#CC79A7", width: 1.5 },
        connectgaps: false,
      },
    ],
    layout: {
      ...sectorShapes(result),
      xaxis: distanceAxis,
      yaxis: { title: { text: "throttle/brake u [-]" }, range: [-1.05, 1.05], zeroline: true },
      hovermode: "x unified",
      meta: { csv: { x: "distance_m", y: "throttle" } },
    },
  };
}

/** The four wheel loads against distance. */
export function wheelLoadsFigure(result) {
  const c = result.channels;
  const loads = result.states.fz_N;
  const colors = ["#0072B2", "#56B4E9", "#D55E00", "#E69F00"];
  return {
    data: ["FL", "FR", "RL", "RR"].map((wheel, w) => ({
      type: "scatter",
      mode: "lines",
      name: `Fz ${wheel}`,
      x: c.distance_m,
      y: loads.map((row) => (row ? row[w] : null)),
      hovertemplate: `${wheel} %{y:.0f} N at %{x:.0f} m<extra></extra>`,
      line: { color: colors[w], width: 1.5, dash: w % 2 ? "dash" : "solid" },
      connectgaps: false,
    })),
    layout: {
      ...sectorShapes(result),
      xaxis: distanceAxis,
      yaxis: { title: { text: "wheel load Fz [N]" } },
      hovermode: "x unified",
      legend: { orientation: "h", y: -0.2 },
      meta: { csv: { x: "distance_m", y: "fz_N" } },
    },
  };
}

/**
 * A lap's time and speed against distance, closed at the finish line: a closed lap's last node
 * lies one mesh cell before its length, where the time is the lap time and the speed the start's.
 * @returns {{d: number[], t: number[], v: number[]}} distance [m], time [s], speed [m/s].
 */
export function lapTimeline(result) {
  const c = result.channels;
  const d = [...c.distance_m];
  const t = [...c.time_s];
  const v = [...c.speed_mps];
  const length = result.track?.length_m;
  if (typeof length === "number" && length > d[d.length - 1] + 1e-9) {
    d.push(length);
    t.push(result.lap_time_s);
    v.push(result.track?.closed === false ? v[v.length - 1] : v[0]);
  }
  return { d, t, v };
}

/** Linear interpolation of (xs, ys) at x; null outside [xs[0], xs[last]]. */
export function interpolate(xs, ys, x) {
  const n = xs.length;
  if (!n || x < xs[0] - 1e-9 || x > xs[n - 1] + 1e-9) return null;
  let lo = 0;
  let hi = n - 1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (xs[mid] <= x) lo = mid;
    else hi = mid;
  }
  if (hi === lo || xs[hi] === xs[lo]) return ys[lo];
  const w = (x - xs[lo]) / (xs[hi] - xs[lo]);
  return ys[lo] + w * (ys[hi] - ys[lo]);
}

/**
 * Delta time and Δ speed of a lap against a reference lap at the reference's distances:
 * Δt(s) = t(s) − t_ref(s) (positive: behind the reference), Δv(s) = v(s) − v_ref(s).
 * @returns {{distance_m: number[], delta_time_s: (number|null)[], delta_speed_kph: (number|null)[]}}
 */
export function lapDelta(reference, other) {
  const a = lapTimeline(reference);
  const b = lapTimeline(other);
  const deltaTime = a.d.map((d, n) => {
    const t = interpolate(b.d, b.t, d);
    return t === null ? null : t - a.t[n];
  });
  const deltaSpeed = a.d.map((d, n) => {
    const v = interpolate(b.d, b.v, d);
    return v === null ? null : kph(v - a.v[n]);
  });
  return { distance_m: a.d, delta_time_s: deltaTime, delta_speed_kph: deltaSpeed };
}

/** Sector times of a measured lap: its time at each sector's start and at the lap's end. */
export function measuredSectorTimes(result) {
  const measured = result.measured;
  if (!measured) return null;
  const d = [...result.channels.distance_m];
  const t = [...measured.time_s];
  const length = result.track?.length_m ?? d[d.length - 1];
  if (length > d[d.length - 1] + 1e-9) {
    d.push(length);
    t.push(measured.lap_time_s);
  }
  const sectors = result.sectors ?? [];
  return sectors.map((s, k) => {
    const end = k + 1 < sectors.length ? sectors[k + 1].start_m : length;
    const t0 = interpolate(d, t, s.start_m);
    const t1 = interpolate(d, t, end);
    return t0 === null || t1 === null ? null : t1 - t0;
  });
}
