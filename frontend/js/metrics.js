// Labels and display units of result metrics, read from the SI unit suffix of their names.

import { STANDARD_GRAVITY_MPS2, fmt } from "./units.js";

// Longest suffixes first so `_Nm_per_deg` wins over `_deg`.
const SUFFIXES = [
  ["_deg_per_g", "deg/g", 1],
  ["_Nm_per_deg", "N·m/deg", 1],
  ["_N_per_deg", "N/deg", 1],
  ["_mps2", "g", 1 / STANDARD_GRAVITY_MPS2],
  ["_radps", "rad/s", 1],
  ["_mps", "km/h", 3.6],
  ["_kph", "km/h", 1],
  ["_Nm", "N·m", 1],
  ["_deg", "deg", 1],
  ["_N", "N", 1],
  ["_m", "mm", 1000],
  ["_W", "kW", 1e-3],
];

const LABELS = {
  max_trim_ay: "Max trimmed ay",
  max_ay: "Max ay",
  limit_yaw_moment: "Yaw moment at max ay",
  understeer_gradient: "Understeer gradient",
  stability: "Stability ∂N/∂β",
  control: "Control ∂N/∂δ",
};

/**
 * Describe one metric for display.
 * @param {string} key SI-suffixed name, e.g. `max_trim_ay_mps2`, `stability_limit_Nm_per_deg_right`.
 * @param {number} value SI value.
 * @returns {{label: string, unit: string, value: number}} engineering-unit value.
 */
export function describeMetric(key, value) {
  let base = key;
  let side = "";
  if (base.endsWith("_right")) {
    base = base.slice(0, -"_right".length);
    side = " (right turn)";
  }
  for (const [suffix, unit, factor] of SUFFIXES) {
    const at = base.indexOf(suffix);
    if (at > 0 && (at + suffix.length === base.length || base[at + suffix.length] === "_")) {
      const stem = base.slice(0, at);
      const qualifier = base.slice(at + suffix.length).replaceAll("_", " ").trim();
      const label = (LABELS[stem] ?? humanise(stem)) + (qualifier ? ` (${qualifier})` : "") + side;
      return { label, unit, value: typeof value === "number" ? value * factor : value };
    }
  }
  return { label: (LABELS[base] ?? humanise(base)) + side, unit: "", value };
}

function humanise(stem) {
  const text = stem.replaceAll("_", " ");
  return text.charAt(0).toUpperCase() + text.slice(1);
}

/** The scalar (numeric or null) metrics of a result, in display order. */
export function scalarMetrics(metrics) {
  if (!metrics) return [];
  const known = Object.keys(LABELS);
  const rank = (key) => {
    const index = known.findIndex((stem) => key.startsWith(stem));
    return index < 0 ? known.length : index;
  };
  return Object.entries(metrics)
    .filter(([, value]) => typeof value === "number" || value === null)
    .sort(([a], [b]) => rank(a) - rank(b) || a.localeCompare(b))
    .map(([key, value]) => ({ key, ...describeMetric(key, value) }));
}

/** "Max trimmed ay: 1.234 g" lines for a plot annotation. */
export function metricLines(metrics) {
  return scalarMetrics(metrics).map((m) => `${m.label}: ${fmt(m.value)}${m.unit ? ` ${m.unit}` : ""}`);
}
