// A job's run conditions (its kind and normalised parameters) as short text for tables, plot
// exports and the comparison's condition check.

import { fmt, inG } from "./units.js";

const KIND_TITLES = {
  ymd: "Yaw moment diagram",
  gg: "g-g-V envelopes",
  wt: "Weight transfer",
  handling: "Handling summary",
  sweep: "Parameter sweep",
  solve: "Operating point",
  lap: "Lap",
};

export function kindTitle(kind) {
  return KIND_TITLES[kind] ?? kind;
}

function range(spec, unit) {
  if (!spec || typeof spec !== "object") return null;
  return `${fmt(spec.start)}..${fmt(spec.stop)}${unit} (${spec.count})`;
}

/**
 * "100 km/h · β −8..8° (17) · δ −8..8° (17) · at 0 g · fast" from a job's parameters.
 * @param {Object} params normalised job parameters (SI names, SPEC §7).
 */
export function conditionsText(params = {}) {
  const parts = [];
  const p = params ?? {};
  if (p.speed_kph !== undefined && p.speed_kph !== null) {
    parts.push(`${Array.isArray(p.speed_kph) ? p.speed_kph.map((v) => fmt(v)).join("/") : fmt(p.speed_kph)} km/h`);
  }
  if (p.parameter) parts.push(`${p.parameter} × ${Array.isArray(p.values) ? p.values.length : "?"}`);
  if (p.beta_deg !== undefined) parts.push(typeof p.beta_deg === "number" ? `β ${fmt(p.beta_deg)}°` : `β ${range(p.beta_deg, "°")}`);
  if (p.steer_deg !== undefined) parts.push(typeof p.steer_deg === "number" ? `δ ${fmt(p.steer_deg)}°` : `δ ${range(p.steer_deg, "°")}`);
  if (p.rack_mm) parts.push(`rack ${range(p.rack_mm, " mm")}`);
  if (typeof p.throttle === "number") parts.push(`throttle u ${fmt(p.throttle, 3)}`);
  else if ("tangential_accel_mps2" in p) parts.push(`at ${fmt(inG(p.tangential_accel_mps2 ?? 0), 3)} g`);
  if (typeof p.ay_mps2 === "number") parts.push(`ay ${fmt(inG(p.ay_mps2), 3)} g`);
  if (typeof p.ax_mps2 === "number") parts.push(`ax ${fmt(inG(p.ax_mps2), 3)} g`);
  if (p.ax_levels !== undefined) parts.push(`${p.ax_levels} ax levels`);
  if (Array.isArray(p.radius_m)) parts.push(`R ${p.radius_m.map((r) => fmt(r)).join("/")} m`);
  if (p.track_sha256) parts.push(`track ${String(p.track_sha256).slice(0, 8)}`);
  if (p.method && p.method !== "fast") parts.push(`method ${p.method}`);
  return parts.join(" · ");
}
