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
 * Plan view of the car (front up) with the four wheel loads: marker area ∝ load.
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
  const maxLoad = Math.max(1, ...cases.flatMap(([, B]) => B.wheel_loads_N ?? []).map(Math.abs));
  const data = cases.map(([key, B], k) => {
    const offset = (k - (cases.length - 1) / 2) * 0.28;
    return {
      type: "scatter",
      mode: "markers+text",
      name: `${key} wheel loads`,
      x: positions.map(([x]) => x + offset),
      y: positions.map(([, y]) => y),
      text: (B.wheel_loads_N ?? []).map((load, w) => `${names[w]} ${fmt(load, 4)} N`),
      textposition: positions.map(([, y]) => (y > 0 ? "top center" : "bottom center")),
      customdata: (B.wheel_loads_N ?? []).map((load, w) => [names[w], load]),
      meta: { columns: ["wheel", "fz_N"] },
      hovertemplate: `${key}: %{customdata[0]} %{customdata[1]:.0f} N<extra></extra>`,
      marker: {
        size: (B.wheel_loads_N ?? []).map((load) => 12 + 38 * Math.sqrt(Math.max(0, load) / maxLoad)),
        color: k === 0 ? "rgba(86,180,233,0.75)" : "rgba(213,94,0,0.75)",
        line: { color: "#222", width: 1 },
      },
    };
  });
  const half = Math.max(tf, tr) / 2;
  return {
    data,
    layout: {
      xaxis: { title: { text: "lateral position [m] (left ← → right)" }, range: [-half - 0.8, half + 0.8], zeroline: false },
      yaxis: { title: { text: "longitudinal position [m] (front up)" }, scaleanchor: "x", range: [-b - 0.8, a + 0.8], zeroline: false },
      shapes: [
        { type: "rect", x0: -tf / 2 + 0.15, x1: tf / 2 - 0.15, y0: -b - 0.3, y1: a + 0.35, line: { color: "#666" }, fillcolor: "rgba(200,200,200,0.2)" },
        { type: "line", x0: -tf / 2, x1: tf / 2, y0: a, y1: a, line: { color: "#999", dash: "dot" } },
        { type: "line", x0: -tr / 2, x1: tr / 2, y0: -b, y1: -b, line: { color: "#999", dash: "dot" } },
      ],
      annotations: [{ x: 0, y: a + 0.55, text: "front ↑ (left turn: ay to the left)", showarrow: false, font: { size: 11 } }],
      hovermode: "closest",
    },
  };
}
