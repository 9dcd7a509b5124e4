// The lap viewer (SPEC §8): lap and sector times, speed and accelerations against distance, the
// track map coloured by speed or limit, the car's state along the lap, a measured lap with its
// delta time and the fitted grip factor, and the g-g-V the lap ran on.

import { append, clear, el, table } from "../dom.js";
import { plotPanel } from "../plot-panel.js";
import {
  accelerationFigure,
  measuredDeltaFigure,
  measuredSectorTimes,
  speedFigure,
  statesAnglesFigure,
  statesThrottleFigure,
  trackMapFigure,
  wheelLoadsFigure,
} from "../plots/lap.js";
import { fmt, inG, kph } from "../units.js";

/** "1:23.456" for a lap time [s] of a minute or more, else "23.456 s". */
export function lapTimeText(seconds) {
  if (typeof seconds !== "number") return "–";
  if (seconds < 60) return `${seconds.toFixed(3)} s`;
  const minutes = Math.floor(seconds / 60);
  return `${minutes}:${(seconds - 60 * minutes).toFixed(3).padStart(6, "0")} (${seconds.toFixed(3)} s)`;
}

const percent = (share) => (typeof share === "number" ? `${fmt(100 * share, 3)} %` : "–");

function summaryPanel(result) {
  const track = result.track ?? {};
  const m = result.metrics ?? {};
  const shares = Object.entries(m)
    .filter(([key, value]) => key.startsWith("time_share_") && typeof value === "number" && value > 0)
    .map(([key, value]) => `${key.replace("time_share_", "").replace("_", " ")} ${percent(value)}`);
  const warnings = [...(track.warnings ?? []), ...(result.warnings ?? [])];
  return el(
    "section",
    { class: "panel", "data-testid": "lap-summary" },
    el("h3", {}, "Lap time ", el("span", { "data-testid": "lap-time" }, lapTimeText(result.lap_time_s))),
    el(
      "p",
      {},
      `On ${track.name ?? "the track"}: ${fmt((track.length_m ?? 0) / 1000, 4)} km, ${track.closed === false ? "open" : "closed"}, ${track.form ?? ""} form, `,
      `${track.nodes ?? result.channels.distance_m.length} points every ${fmt(track.mesh_m, 3)} m, ${track.corners ?? "?"} corners, tightest radius ${fmt(track.tightest_radius_m, 3)} m. `,
      `Speed ${fmt(m.min_speed_kph, 4)} to ${fmt(m.max_speed_kph, 4)} km/h (mean ${fmt(m.mean_speed_kph, 4)}; top speed ${fmt(result.envelope?.top_speed_kph, 4)}). `,
      shares.length ? `Time by limit: ${shares.join(", ")}. ` : "",
      `${result.sweeps ?? "?"} sweep pair${result.sweeps === 1 ? "" : "s"}.`,
    ),
    warnings.length ? el("div", { class: "warning", "data-testid": "lap-warnings" }, el("ul", {}, warnings.map((w) => el("li", {}, w)))) : null,
  );
}

function sectorTable(result) {
  const measured = measuredSectorTimes(result);
  const sectors = result.sectors ?? [];
  const length = result.track?.length_m;
  const rows = sectors.map((s, k) => {
    const end = k + 1 < sectors.length ? sectors[k + 1].start_m : length;
    const cells = [`S${s.index}`, fmt(s.start_m, 5), fmt(end, 5), fmt(s.time_s, 5)];
    if (measured) {
      const time = measured[k];
      cells.push(fmt(time, 5), typeof time === "number" ? `${time - s.time_s > 0 ? "+" : ""}${(time - s.time_s).toFixed(3)}` : "–");
    }
    return cells;
  });
  const total = ["Lap", "0", fmt(length, 5), fmt(result.lap_time_s, 5)];
  if (measured) {
    const lap = result.measured.lap_time_s;
    total.push(fmt(lap, 5), `${lap - result.lap_time_s > 0 ? "+" : ""}${(lap - result.lap_time_s).toFixed(3)}`);
  }
  rows.push(total.map((cell) => el("strong", {}, cell)));
  const headers = ["Sector", "from [m]", "to [m]", "time [s]", ...(measured ? ["measured [s]", "measured − simulated [s]"] : [])];
  return el("section", { class: "panel" }, el("h3", {}, "Sectors"), table(headers, rows, { class: "grid", "data-testid": "lap-sectors" }));
}

function measuredPanel(result) {
  const m = result.measured;
  const fitted = m.fitted ?? {};
  return el(
    "section",
    { class: "panel", "data-testid": "lap-measured" },
    el("h3", {}, `Measured lap: ${m.source ?? "log"}`),
    el(
      "p",
      {},
      `Measured ${lapTimeText(m.lap_time_s)} against ${lapTimeText(result.lap_time_s)} simulated (speed RMS error ${fmt(kph(m.rms_speed_error_mps), 4)} km/h; the log's distance scaled by ${fmt(m.distance_scale, 5)} to the track's length). `,
      el("strong", { "data-testid": "grip-factor" }, `Fitted grip factor ${fmt(m.grip_factor, 4)}`),
      ` (one scale on the whole g-g-V, least squares on the speed trace): ${lapTimeText(fitted.lap_time_s)}, speed RMS error ${fmt(kph(fitted.rms_speed_error_mps), 4)} km/h.`,
    ),
  );
}

function envelopeTable(result) {
  const e = result.envelope ?? {};
  const speeds = e.speeds_kph ?? [];
  const rows = speeds.map((v, k) => [fmt(v, 4), fmt(inG(e.lateral_limit_mps2?.[k])), fmt(inG(e.lateral_limit_right_mps2?.[k])), fmt(inG(e.drive_limit_mps2?.[k])), fmt(inG(e.braking_limit_mps2?.[k]))]);
  return el(
    "section",
    { class: "panel" },
    el("h3", {}, "The g-g-V the lap ran on"),
    el("p", { class: "muted" }, `Top speed ${fmt(e.top_speed_kph, 4)} km/h${e.grip_scale !== undefined && e.grip_scale !== 1 ? `; grip scaled by ${fmt(e.grip_scale, 4)}` : ""}.`),
    table(["V [km/h]", "lateral, left [g]", "lateral, right [g]", "drive [g]", "braking [g]"], rows, { class: "grid", "data-testid": "lap-envelope" }),
  );
}

/**
 * Draw a lap result.
 * @param {HTMLElement} container
 * @param {Object} result the lap result JSON.
 * @param {string} name label of the result (setup and revision).
 * @param {Object} context what the exports say about themselves.
 */
export function renderLap(container, result, name, context) {
  const mapHolder = el("div");
  const colour = el("select", { id: "lap-map-colour" }, el("option", { value: "speed" }, "speed"), el("option", { value: "limit" }, "what limits the car"));
  const drawMap = () => {
    clear(mapHolder).append(
      plotPanel(`Track map by ${colour.value === "limit" ? "limit" : "speed"} — ${name}`, trackMapFigure(result, colour.value), `lap-map-${name}`, {
        height: 620,
        testid: "lap-map",
        context,
        tools: [el("label", { for: colour.id }, "Colour by "), colour],
      }),
    );
  };
  colour.addEventListener("change", drawMap);
  const states = result.states;
  // dom.append skips the blocks a lap does not have (Node.append would write "null").
  append(container, [
    summaryPanel(result),
    sectorTable(result),
    result.measured ? measuredPanel(result) : null,
    plotPanel(`Speed against distance — ${name}`, speedFigure(result, name), `lap-speed-${name}`, { height: 420, testid: "lap-speed", context }),
    result.measured ? plotPanel(`Delta time, measured − simulated — ${name}`, measuredDeltaFigure(result), `lap-delta-${name}`, { height: 360, testid: "lap-delta", context }) : null,
    plotPanel(`Accelerations against distance — ${name}`, accelerationFigure(result), `lap-accel-${name}`, { height: 360, testid: "lap-accel", context }),
    mapHolder,
    states
      ? [
          el("p", { class: "muted", "data-testid": "lap-states-note" }, `Car state from the trim solver at each point: ${fmt(100 * (states.converged_share ?? 0), 4)} % of the points trimmed; the others are gaps.`),
          plotPanel(`Body slip, steer and roll — ${name}`, statesAnglesFigure(result), `lap-angles-${name}`, { height: 360, testid: "lap-states", context }),
          plotPanel(`Throttle and brake — ${name}`, statesThrottleFigure(result), `lap-throttle-${name}`, { height: 300, testid: "lap-throttle", context }),
          plotPanel(`Wheel loads — ${name}`, wheelLoadsFigure(result), `lap-loads-${name}`, { height: 360, testid: "lap-loads", context }),
        ]
      : null,
    envelopeTable(result),
  ]);
  drawMap();
}
