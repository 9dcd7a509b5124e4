// Comparison of two or more laps (SPEC §8, issue 15's Δ lap speed and delta time): speed
// overlaid against distance, the delta time and the Δ speed of each lap against the chosen
// reference, and the sector deltas. A lap on another track is still drawn against distance;
// the comparison's condition warnings say the tracks differ.

import { el, escapeForPlotly, table } from "../dom.js";
import { plotPanel } from "../plot-panel.js";
import { lapDelta, sectorShapes } from "../plots/lap.js";
import { fmt, kph } from "../units.js";

const deltaText = (delta) => (typeof delta === "number" ? (Math.abs(delta) < 5e-4 ? "0.000" : `${delta > 0 ? "+" : ""}${delta.toFixed(3)}`) : "–");
// Less time is better: a negative delta is green.
const verdict = (delta) => (typeof delta !== "number" || Math.abs(delta) < 5e-4 ? "neutral" : delta < 0 ? "better" : "worse");

function sectorDeltaTable(results, labels, referenceIndex, laps) {
  const reference = results[referenceIndex];
  const others = laps.filter((k) => k !== referenceIndex);
  const sectors = reference.sectors ?? [];
  const timeOf = (result, index) => result.sectors?.find((s) => s.index === index)?.time_s;
  const row = (title, pick) =>
    el(
      "tr",
      {},
      el("th", { scope: "row" }, title),
      el("td", { class: "num reference" }, fmt(pick(reference), 6)),
      others.map((k) => el("td", { class: "num" }, fmt(pick(results[k]), 6))),
      others.map((k) => {
        const a = pick(reference);
        const b = pick(results[k]);
        const delta = typeof a === "number" && typeof b === "number" ? b - a : null;
        const v = verdict(delta);
        return el("td", { class: `num ${v}`, title: v === "neutral" ? "" : `${v === "better" ? "faster" : "slower"} than the reference` }, deltaText(delta), v === "better" ? " ▲" : v === "worse" ? " ▼" : "");
      }),
    );
  const rows = [...sectors.map((s) => row(`S${s.index} (from ${fmt(s.start_m, 5)} m)`, (r) => timeOf(r, s.index))), row("Lap", (r) => r.lap_time_s)];
  return el(
    "section",
    { class: "panel" },
    el("h3", {}, `Sector times against ${labels[referenceIndex]}`),
    table(["Sector", `${labels[referenceIndex]} (reference) [s]`, ...others.map((k) => `${labels[k]} [s]`), ...others.map((k) => `Δ ${labels[k]} [s]`)], rows, { class: "grid deltas", "data-testid": "lap-sector-deltas" }),
    el("p", { class: "muted" }, "Green ▲: faster than the reference; red ▼: slower."),
  );
}

/**
 * Append the lap comparison to a comparison page.
 * @param {Object} options `container`, `results`, `labels`, `referenceIndex`, `laps` (indices of
 *   the lap results), `context` (exports), `colorOf(k)`, `tag(traces, k)` (marks traces with
 *   their job for the legend toggles), `drawn(plot)`.
 */
export function lapComparison({ container, results, labels, referenceIndex, laps, context, colorOf, tag, drawn }) {
  const order = [...laps.filter((k) => k !== referenceIndex), ...laps.filter((k) => k === referenceIndex)];
  const speedTraces = [];
  for (const k of order) {
    const c = results[k].channels;
    const label = escapeForPlotly(labels[k]);
    speedTraces.push(
      ...tag(
        [
          {
            type: "scatter",
            mode: "lines",
            name: label,
            x: c.distance_m,
            y: c.speed_mps.map(kph),
            customdata: c.time_s.map((t, n) => [t, c.limit[n]]),
            meta: { columns: ["time_s", "limit"], label: labels[k] },
            hovertemplate: `${label}<br>%{x:.0f} m: %{y:.1f} km/h, t %{customdata[0]:.2f} s (%{customdata[1]})<extra></extra>`,
            line: { color: colorOf(k), width: k === referenceIndex ? 2.4 : 1.5 },
            opacity: k === referenceIndex ? 1 : 0.8,
          },
        ],
        k,
      ),
    );
  }
  const reference = results[referenceIndex];
  const shapes = sectorShapes(reference);
  const distanceAxis = { title: { text: "distance [m]" }, zeroline: false };
  container.append(
    plotPanel("Speed against distance (laps overlaid)", { data: speedTraces, layout: { ...shapes, xaxis: distanceAxis, yaxis: { title: { text: "speed [km/h]" } }, hovermode: "closest", legend: { orientation: "h", y: -0.2 }, meta: { csv: { x: "distance_m", y: "speed_kph" } } } }, "lap-speed-compare", {
      height: 440,
      testid: "compare-lap-speed",
      context,
      onDrawn: drawn,
    }),
  );
  const others = laps.filter((k) => k !== referenceIndex);
  if (!others.length) return;
  const timeTraces = [];
  const speedDeltaTraces = [];
  for (const k of others) {
    const delta = lapDelta(reference, results[k]);
    const label = escapeForPlotly(labels[k]);
    const line = { color: colorOf(k), width: 1.8 };
    timeTraces.push(
      ...tag([{ type: "scatter", mode: "lines", name: `${label} − reference`, x: delta.distance_m, y: delta.delta_time_s, meta: { label: `${labels[k]} − reference` }, hovertemplate: `${label} − reference<br>%{x:.0f} m: Δt %{y:+.3f} s<extra></extra>`, line }], k),
    );
    speedDeltaTraces.push(
      ...tag([{ type: "scatter", mode: "lines", name: `${label} − reference`, x: delta.distance_m, y: delta.delta_speed_kph, meta: { label: `${labels[k]} − reference` }, hovertemplate: `${label} − reference<br>%{x:.0f} m: Δv %{y:+.2f} km/h<extra></extra>`, line }], k),
    );
  }
  const deltaLayout = (title, column) => ({ ...shapes, xaxis: distanceAxis, yaxis: { title: { text: title }, zeroline: true, zerolinewidth: 2 }, hovermode: "closest", legend: { orientation: "h", y: -0.2 }, meta: { csv: { x: "distance_m", y: column } } });
  container.append(
    plotPanel(`Delta time against ${labels[referenceIndex]} (+: behind the reference)`, { data: timeTraces, layout: deltaLayout("delta time Δt = t − t_reference [s]", "delta_time_s") }, "lap-delta-compare", { height: 400, testid: "compare-lap-delta", context, onDrawn: drawn }),
    plotPanel(`Δ speed against ${labels[referenceIndex]}`, { data: speedDeltaTraces, layout: deltaLayout("Δ speed = V − V_reference [km/h]", "delta_speed_kph") }, "lap-dspeed-compare", { height: 380, testid: "compare-lap-dspeed", context, onDrawn: drawn }),
    sectorDeltaTable(results, labels, referenceIndex, laps),
  );
}
