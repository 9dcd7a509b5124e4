// Names of studies and optimisations (SPEC §9): the parameters a study may vary with their
// display units and labels, and the scalar outputs each analysis kind has.

import { FIELD_GROUPS } from "./setup-fields.js";
import { fromDisplay, toDisplay } from "./units.js";

/** Analysis kinds a study or an optimisation runs (cornerlab.study.ANALYSES). */
export const ANALYSIS_KINDS = [
  ["ymd", "Yaw moment diagram metrics"],
  ["solve", "One operating point"],
  ["gg", "g-g-V extremes"],
  ["lap", "Lap time"],
];

// The analysis' own parameters a study may vary (the `params.` paths), with display units.
export const ANALYSIS_PARAMETERS = [
  { path: "params.speed_kph", label: "Analysis: speed", unit: "km/h" },
  { path: "params.beta_deg", label: "Analysis: body slip β", unit: "deg" },
  { path: "params.steer_deg", label: "Analysis: steer δ", unit: "deg" },
];

export const SETUP_PARAMETERS = FIELD_GROUPS.flatMap((group) =>
  group.fields.filter((f) => f.unit !== undefined && !f.nullable).map((f) => ({ path: f.path, label: `${group.title}: ${f.label}`, unit: f.unit })),
);

/** The display unit of a parameter path (setup field or analysis parameter). */
export function parameterUnit(path) {
  return [...SETUP_PARAMETERS, ...ANALYSIS_PARAMETERS].find((p) => p.path === path)?.unit ?? "";
}

/** A study parameter's label for tables and axes ("Aero: Balance front (0..1)"). */
export function parameterLabel(path) {
  return [...SETUP_PARAMETERS, ...ANALYSIS_PARAMETERS].find((p) => p.path === path)?.label ?? path;
}

// SI value <-> display value of a parameter ("" units are unscaled; "km/h" of `_kph` too).
const factorOf = (path) => (path.endsWith("_kph") ? "" : parameterUnit(path));
export const parameterToDisplay = (path, value) => (typeof value === "number" ? toDisplay(value, factorOf(path)) : value);
export const parameterFromDisplay = (path, value) => fromDisplay(value, factorOf(path));

/**
 * Names of scalar outputs each analysis has (those of `cornerlab.study.ANALYSES`); the service
 * refuses any other name with the list of those that exist.
 * @param {string} kind analysis kind.
 * @param {Object} params its parameters (a g-g's outputs are named after its speeds).
 */
export function outputSuggestions(kind, params = {}) {
  if (kind === "ymd") {
    return [
      "max_trim_ay_mps2",
      "understeer_gradient_deg_per_g",
      "limit_yaw_moment_Nm",
      "max_ay_mps2",
      "max_stable_trim_ay_mps2",
      "stability_Nm_per_deg",
      "control_Nm_per_deg",
      "stability_limit_Nm_per_deg",
      "control_limit_Nm_per_deg",
    ];
  }
  if (kind === "solve") return ["ay_mps2", "yaw_moment_Nm", "yaw_moment_coefficient", "ax_mps2", "roll_deg", "throttle", "yaw_rate_radps"];
  if (kind === "gg") {
    const speeds = Array.isArray(params.speed_kph) ? params.speed_kph : [];
    const key = (v) => `${String(Number(Number(v).toPrecision(6))).replace(".", "_")}kph`;
    return [...speeds.flatMap((v) => ["lateral", "drive", "braking"].map((limit) => `${limit}_limit_${key(v)}_mps2`)), "top_speed_kph"];
  }
  if (kind === "lap") {
    return ["lap_time_s", "mean_speed_kph", "min_speed_kph", "max_speed_kph", "time_share_lateral", "time_share_drive", "time_share_powertrain", "time_share_brakes"];
  }
  return [];
}
