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
  lap: "Lap time",
  study: "Study",
  optimise: "Optimisation",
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
  const p = params ?? {};
  // A study or optimisation spec: its design and the analysis each sample runs.
  if (Array.isArray(p.parameters) && p.analysis) return specText(p);
  const parts = [];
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
  if (Array.isArray(p.radius_m)) parts.push(`R ${p.radius_m.map((r) => fmt(r)).join("/")} m`);
  if (p.track_sha256 || p.track_csv) {
    const name = p.track_name && p.track_name !== "track" ? `${p.track_name} ` : "";
    const sha = p.track_sha256 ? `(${String(p.track_sha256).slice(0, 8)}) ` : "";
    parts.push(`track ${name}${sha}${p.closed === false ? `open from ${fmt(p.start_speed_kph ?? 0)} km/h` : "closed"}`);
    if (typeof p.mesh_m === "number") parts.push(`mesh ${fmt(p.mesh_m)} m`);
    if (Array.isArray(p.speeds_kph)) parts.push(`g-g-V at ${p.speeds_kph.map((v) => fmt(v)).join("/")} km/h`);
    else if (typeof p.speed_count === "number") parts.push(`${p.speed_count} g-g-V speeds`);
    if (p.states) parts.push("states");
    if (p.measured_sha256 || p.measured_csv) parts.push(`measured ${p.measured_name ?? ""}`.trim());
  }
  if (p.ax_levels !== undefined) parts.push(`${p.ax_levels} ax levels`);
  if (p.method && p.method !== "fast") parts.push(`method ${p.method}`);
  return parts.join(" · ");
}

/** "study grid 2×2 of 2 parameters · YMD 100 km/h · …" or "optimise tpe, budget 8 · …". */
function specText(spec) {
  const parameters = spec.parameters ?? [];
  const analysis = spec.analysis ?? {};
  const inner = conditionsText(analysis.params ?? {});
  const head = [];
  if (spec.objective) {
    head.push(`${spec.objective.sense === "min" ? "minimise" : "maximise"} ${spec.objective.output}`);
    if (spec.constraints?.length) head.push(`${spec.constraints.length} constraint${spec.constraints.length > 1 ? "s" : ""}`);
    head.push(`budget ${spec.budget ?? "?"}`);
    if (spec.method) head.push(`method ${spec.method}`);
    head.push(`seed ${spec.seed ?? 0}`);
  } else {
    const design = spec.design ?? "grid";
    const sizes = parameters.map((q) => (Array.isArray(q.values) ? q.values.length : q.count ?? "?"));
    head.push(design === "grid" ? `grid ${sizes.join("×")}` : `${design} ${spec.samples ?? "?"} samples, seed ${spec.seed ?? 0}`);
  }
  head.push(`${parameters.length} parameter${parameters.length === 1 ? "" : "s"}: ${parameters.map((q) => q.path).join(", ")}`);
  head.push(`${kindTitle(analysis.kind)}${inner ? ` (${inner})` : ""}`);
  return head.join(" · ");
}

/**
 * What a job's progress counts: "samples" of a study, "evaluations" of an optimisation, else the
 * grid "points"; with the number of them.
 * @returns {{unit: string, total: number|null}}
 */
export function progressUnits(job) {
  const p = job?.params ?? {};
  if (job?.kind === "study" && Array.isArray(p.parameters)) {
    const design = p.design ?? "grid";
    const samples =
      design === "grid"
        ? p.parameters.reduce((n, q) => n * (Array.isArray(q.values) ? q.values.length : Number(q.count ?? 0)), 1)
        : Number(p.samples ?? 0);
    // The base run and, unless switched off, two one-at-a-time runs per parameter.
    const total = samples + 1 + (p.tornado === false ? 0 : 2 * p.parameters.length);
    return { unit: "samples", total };
  }
  if (job?.kind === "optimise" && typeof p.budget === "number") return { unit: "evaluations", total: p.budget };
  return { unit: "points", total: job?.grid_points ?? null };
}
