// Weight-transfer breakdown figures (SPEC §6, §7 `wt`: {"linear": B, "solver": B}).

import { fmt } from "../units.js";

const COMPONENTS = [
  ["unsprung_N", "unsprung", "#56b4e9"],
  ["geometric_N", "geometric", "#e69f00"],
  ["elastic_N", "elastic", "#009e73"],
];

/** The breakdowns present in a wt result, in display order. */
export function breakdowns(result) {
  return ["linear", "solver"].filter((key) => result[key]).map((key) => [key, result[key]]);
}

/** Stacked bars per axle (unsprung, geometric, elastic lateral transfer), linear beside solver. */
export function transferBarsFigure(result) {
  const cases = breakdowns(result);
  const categories = [];
  for (const axle of ["front", "rear"]) for (const [key] of cases) categories.push(`${axle} (${key})`);
  const data = COMPONENTS.map(([field, name, color]) => ({
    type: "bar",
    name,
    x: categories,
    y: categories.map((category) => {
      const [axle, rest] = category.split(" ");
      const key = rest.slice(1, -1);
      return result[key]?.[axle]?.[field] ?? null;
    }),
    marker: { color },
    hovertemplate: `${name}: %{y:.0f} N<extra>%{x}</extra>`,
  }));
  return {
    data,
    layout: {
      barmode: "relative",
      xaxis: { title: { text: "axle (model)" } },
      yaxis: { title: { text: "lateral load transfer [N]" } },
    },
  };
}

/**
 * Plan view of the car (front up) with the four wheel loads: disc area ∝ the solver's load,
 * ring ∝ the linear load, each wheel labelled with both.
 * @param {Object} result wt result.
 * @param {Object|null} setup setup JSON for the wheel positions (a, b, tracks); nominal if null.
 */
export function planViewFigure(result, setup) {
  const wheelbase = setup?.geometry?.wheelbase_m ?? 2.6;
  const a = setup?.mass?.cg_to_front_axle_m ?? wheelbase / 2;
  const b = wheelbase - a;
  const tf = setup?.geometry?.track_front_m ?? 1.6;
  const tr = setup?.geometry?.track_rear_m ?? 1.6;
  // Plot x is the vehicle's -y (left wheels on the left of the page), plot y the vehicle's x.
  const positions = [
    [-tf / 2, a],
    [tf / 2, a],
    [-tr / 2, -b],
    [tr / 2, -b],
  ];
  const names = ["FL", "FR", "RL", "RR"];
  const cases = breakdowns(result);
  const loads = Object.fromEntries(cases.map(([key, B]) => [key, B.wheel_loads_N ?? [null, null, null, null]]));
  const maxLoad = Math.max(1, ...Object.values(loads).flat().filter((v) => v !== null).map(Math.abs));
  const size = (load) => 10 + 46 * Math.sqrt(Math.max(0, load ?? 0) / maxLoad);
  const primary = loads.solver ? "solver" : cases[0]?.[0];
  const label = (w) => {
    const parts = cases.map(([key]) => `${key} ${fmt(loads[key][w], 4)} N`);
    return `${names[w]}: ${parts.join(", ")}`;
  };
  // The ring (linear) is drawn over the disc (solver) so both stay visible.
  const order = [...cases].sort(([k1], [k2]) => (k1 === primary ? -1 : k2 === primary ? 1 : 0));
  const data = order.map(([key]) => ({
    type: "scatter",
    mode: key === primary ? "markers+text" : "markers",
    name: `${key} wheel loads`,
    x: positions.map(([x]) => x),
    y: positions.map(([, y]) => y),
    text: key === primary ? names.map((_, w) => label(w)) : undefined,
    textposition: positions.map(([x]) => (x < 0 ? "middle left" : "middle right")),
    customdata: loads[key].map((load, w) => [names[w], load]),
    meta: { columns: ["wheel", "fz_N"] },
    hovertemplate: `${key}: %{customdata[0]} %{customdata[1]:.0f} N<extra></extra>`,
    marker:
      key === primary
        ? { size: loads[key].map(size), color: "rgba(213,94,0,0.7)", line: { color: "#222", width: 1 } }
        : { size: loads[key].map(size), symbol: "circle-open", color: "#0072B2", line: { width: 2 } },
  }));
  const half = Math.max(tf, tr) / 2;
  const wheel = ([x, y]) => ({
    type: "rect",
    x0: x - 0.11,
    x1: x + 0.11,
    y0: y - 0.33,
    y1: y + 0.33,
    line: { color: "#333" },
    fillcolor: "rgba(60,60,60,0.25)",
    layer: "below",
  });
  return {
    data,
    layout: {
      xaxis: { title: { text: "lateral position [m] (left ← → right)" }, range: [-half - 2.2, half + 2.2], zeroline: false },
      yaxis: { title: { text: "longitudinal position [m] (front up)" }, scaleanchor: "x", range: [-b - 0.8, a + 0.8], zeroline: false },
      shapes: [
        {
          type: "rect",
          x0: -half + 0.2,
          x1: half - 0.2,
          y0: -b - 0.45,
          y1: a + 0.55,
          line: { color: "#666" },
          fillcolor: "rgba(200,200,200,0.2)",
          layer: "below",
        },
        ...positions.map(wheel),
      ],
      annotations: [{ x: 0, y: a + 0.7, text: "front ↑ (seen from above; ay > 0 is a left turn)", showarrow: false, font: { size: 11 } }],
      hovermode: "closest",
    },
  };
}

/**
 * Weight-transfer comparison: the front share of the lateral load transfer (LLTD, linear and
 * solver) and the four wheel loads of each result, side by side.
 * @param {Object[]} results wt result JSON bodies.
 * @param {string[]} labels one per result (plotly-escaped).
 * @param {string[]} colors one per result.
 * @returns {{lltd: Object, loads: Object}} two figures.
 */
export function wtCompareFigures(results, labels, colors) {
  const lltd = {
    data: results.map((result, k) => ({
      type: "bar",
      name: labels[k],
      x: ["linear", "solver"],
      y: [result.linear?.lltd_front, result.solver?.lltd_front].map((v) => (typeof v === "number" ? 100 * v : null)),
      marker: { color: colors[k] },
      meta: { label: labels[k] },
      hovertemplate: `${labels[k]}: %{y:.2f} % front (%{x})<extra></extra>`,
    })),
    layout: {
      barmode: "group",
      xaxis: { title: { text: "model" } },
      yaxis: { title: { text: "LLTD front share [%]" } },
      meta: { csv: { x: "model", y: "lltd_front_percent" } },
    },
  };
  const wheels = ["FL", "FR", "RL", "RR"];
  const loads = {
    data: results.map((result, k) => {
      const source = result.solver ? "solver" : "linear";
      return {
        type: "bar",
        name: `${labels[k]} (${source})`,
        x: wheels,
        y: result[source]?.wheel_loads_N ?? [],
        marker: { color: colors[k] },
        meta: { label: `${labels[k]} (${source})` },
        hovertemplate: `${labels[k]} %{x}: %{y:.0f} N<extra>${source}</extra>`,
      };
    }),
    layout: {
      barmode: "group",
      xaxis: { title: { text: "wheel" } },
      yaxis: { title: { text: "wheel load Fz [N]" } },
      meta: { csv: { x: "wheel", y: "fz_N" } },
    },
  };
  return { lltd, loads };
}
