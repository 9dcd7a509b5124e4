// Labels and display units of result metrics, read from the SI unit suffix of their names.

import { fmt, unitOfName } from "./units.js";

const LABELS = {
  max_trim_ay: "Max trimmed ay",
  max_stable_trim_ay: "Max stable trimmed ay",
  max_ay: "Max ay",
  limit_yaw_moment: "Yaw moment at max ay",
  understeer_gradient: "Understeer gradient",
  stability: "Stability ∂N/∂β",
  control: "Control ∂N/∂δ",
  lltd_front: "LLTD (front share), linear",
  solver_lltd_front: "LLTD (front share), solver",
  roll_gradient: "Roll gradient, linear",
  solver_roll: "Roll angle, solver",
  weight_front: "Static front weight share",
  cornering_stiffness_front: "Front axle cornering stiffness",
  cornering_stiffness_rear: "Rear axle cornering stiffness",
  characteristic_speed: "Characteristic speed",
  critical_speed: "Critical speed",
  lap_time: "Lap time",
  grip_factor: "Grip factor (fitted to the measured lap)",
};

// Dimensionless shares that engineers read in percent.
const SHARES = new Set(["lltd_front", "solver_lltd_front", "weight_front"]);

/**
 * Describe one metric for display.
 * @param {string} key SI-suffixed name, e.g. `max_trim_ay_mps2`, `stability_limit_Nm_per_deg`,
 *   `max_ay_right_mps2` (`right`: the right-turn value of an asymmetric car).
 * @param {number} value SI value.
 * @returns {{label: string, unit: string, value: number, factor: number}} engineering-unit value.
 */
export function describeMetric(key, value) {
  let { stem, unit, factor } = unitOfName(key);
  if (SHARES.has(stem) || stem.startsWith("time_share_")) {
    unit = "%";
    factor = 100;
  }
  const qualifiers = [];
  if (stem.endsWith("_right")) {
    stem = stem.slice(0, -"_right".length);
    qualifiers.push("right turn");
  }
  if (stem.endsWith("_limit") && stem !== "limit") {
    stem = stem.slice(0, -"_limit".length);
    qualifiers.unshift("at the limit");
  } else if (stem === "stability" || stem === "control") qualifiers.unshift("at zero ay");
  const label = (LABELS[stem] ?? humanise(stem)) + (qualifiers.length ? ` (${qualifiers.join(", ")})` : "");
  return { label, unit, factor, value: typeof value === "number" ? value * factor : value };
}

function humanise(stem) {
  // `lateral_limit_100kph` -> "Lateral limit at 100 km/h" (a decimal point is written `_`).
  const text = stem
    .replace(/^circle_(\d+)m_/, "$1 m circle: ")
    .replace(/_(\d+)(?:_(\d+))?kph$/, (_, whole, fraction) => ` at ${whole}${fraction ? `.${fraction}` : ""} km/h`)
    .replaceAll("_", " ");
  return text.charAt(0).toUpperCase() + text.slice(1);
}

/** Display order: the known metrics first, in the order of LABELS. */
export function metricRank(key) {
  const known = Object.keys(LABELS);
  const index = known.findIndex((stem) => key.startsWith(stem));
  return index < 0 ? known.length : index;
}

/** The scalar (numeric or null) metrics of a result, in display order. */
export function scalarMetrics(metrics) {
  if (!metrics) return [];
  return Object.entries(metrics)
    .filter(([, value]) => typeof value === "number" || value === null)
    // `x_g` duplicates `x_mps2`, which is shown in g already.
    .filter(([key]) => !(key.endsWith("_g") && `${key.slice(0, -2)}_mps2` in metrics))
    .sort(([a], [b]) => metricRank(a) - metricRank(b) || (a < b ? -1 : a > b ? 1 : 0))
    .map(([key, value]) => ({ key, ...describeMetric(key, value) }));
}

/** "Max trimmed ay: 1.234 g" lines for a plot annotation (left-turn metrics). */
export function metricLines(metrics) {
  return scalarMetrics(metrics)
    .filter((m) => !m.key.includes("_right"))
    .map((m) => `${m.label}: ${fmt(m.value)}${m.unit ? ` ${m.unit}` : ""}`);
}
