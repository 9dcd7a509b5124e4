// Result viewers: YMD, g-g-V (with measured overlay), weight transfer, handling, sweep; the lap
// (result-lap.js), studies and optimisations (result-study.js).

import { ApiError, api } from "../api.js";
import { conditionsText, kindTitle } from "../conditions.js";
import { clear, el, escapeForPlotly, table } from "../dom.js";
import { describeMetric, scalarMetrics } from "../metrics.js";
import { plotPanel } from "../plot-panel.js";
import { ggLayout, ggTraces, ggvFigure, measuredTrace } from "../plots/gg.js";
import { breakdowns, planViewFigure, transferBarsFigure } from "../plots/wt.js";
import { limitRegion, ymdFigure } from "../plots/ymd.js";
import { labelOfPath, unitOfPath } from "../setup-fields.js";
import { fmt, inG, kph, toDisplay } from "../units.js";
import { renderLap } from "./result-lap.js";
import { renderOptimise, renderStudy } from "./result-study.js";
import { hasResult, partialNote } from "./run.js";

/** Metrics as a table in engineering units. */
export function metricsTable(metrics, testid = "metrics") {
  const rows = scalarMetrics(metrics).map((m) => [m.label, el("span", { class: "num" }, fmt(m.value)), m.unit]);
  return table(["Metric", "Value", "Unit"], rows, { class: "grid metrics", "data-testid": testid });
}

function provenance(job, result, setupName) {
  return el(
    "p",
    { class: "muted" },
    "Setup ",
    el("a", { href: `#/setups/${job.setup_id}` }, setupName ?? `#${job.setup_id}`),
    ` r${job.revision} · job #${job.id} · solver ${result.solver_version ?? "?"} · `,
    el("a", { href: `/api/jobs/${job.id}/result?format=csv`, download: `result-${job.id}.csv` }, "full result CSV"),
    " · ",
    el("a", { href: `/api/jobs/${job.id}/result`, download: `result-${job.id}.json` }, "JSON"),
  );
}

/** Buttons that zoom a YMD plot to its limit region and back to the whole diagram. */
export function zoomButtons(getPlot, getRegion) {
  const zoom = el(
    "button",
    {
      type: "button",
      "data-testid": "zoom-limit",
      onclick: () => {
        const region = getRegion();
        const plot = getPlot();
        if (region && plot) window.Plotly.relayout(plot, { "xaxis.range": region.x, "yaxis.range": region.y });
      },
    },
    "Zoom to the limit",
  );
  const full = el(
    "button",
    {
      type: "button",
      onclick: () => {
        const plot = getPlot();
        if (plot) window.Plotly.relayout(plot, { "xaxis.autorange": true, "yaxis.autorange": true });
      },
    },
    "Whole diagram",
  );
  return [zoom, full];
}

function renderYmd(container, result, setup, name, context) {
  const holder = el("div");
  const axis = el(
    "select",
    { id: "ymd-yaxis" },
    el("option", { value: "cn" }, "C_N (N / m·g·L)"),
    el("option", { value: "n" }, "N [N·m]"),
  );
  let plot = null;
  const draw = () => {
    const figure = ymdFigure(result, { setup, label: name, yAxis: axis.value });
    const tools = zoomButtons(() => plot, () => limitRegion(result, { setup, yAxis: axis.value }));
    const panel = plotPanel(`YMD — ${name}`, figure, `ymd-${name}`, { height: 640, testid: "ymd-plot", context, tools });
    plot = panel.querySelector(".plot");
    clear(holder).append(panel);
  };
  axis.addEventListener("change", draw);
  const converged = (result.points.converged ?? []).flat();
  const failed = converged.filter((c) => !c).length;
  // Why the other points have no equilibrium, and the flags of the valid ones.
  const statuses = (result.points.status ?? []).flat();
  const reasons = {};
  statuses.forEach((status, k) => {
    if (!converged[k]) reasons[status] = (reasons[status] ?? 0) + 1;
  });
  const flagged = (key) => (result.points[key] ?? []).flat().filter((v, k) => v && converged[k]).length;
  const notes = [
    ...Object.entries(reasons).map(([status, count]) => `${count} ${status.replaceAll("_", " ")}`),
    ...[["wheel_lift", "with a lifted wheel"], ["tyre_warning", "with tyre data outside their valid range"],
      ["table_clamped", "with a table read outside its range"]]
      .map(([key, text]) => [flagged(key), text])
      .filter(([count]) => count > 0)
      .map(([count, text]) => `${count} ${text}`),
  ];
  container.append(
    el("div", { class: "toolbar" }, el("label", { for: axis.id }, "Yaw moment axis "), axis),
    holder,
    el(
      "section",
      { class: "panel" },
      el("h3", {}, "Metrics (left turn; _right: right turn)"),
      metricsTable(result.metrics),
      el("p", { class: "muted" }, `${converged.length - failed} of ${converged.length} grid points converged${failed ? "; the others are left out of the lines (legend: not converged)" : ""}.`),
      notes.length ? el("p", { class: "muted", "data-testid": "ymd-point-notes" }, `Points: ${notes.join("; ")}.`) : null,
    ),
  );
  draw();
}

function renderGg(container, result, name, context, job) {
  const holder2d = el("div");
  const usageText = el("p", { "data-testid": "usage", "aria-live": "polite" });
  let telemetry = null;
  const draw2d = () => {
    const data = ggTraces(result, { label: name });
    if (telemetry) {
      data.push(measuredTrace(telemetry.data, telemetry.usage));
      const pct = (u) => `${fmt(100 * u, 3)} %`;
      usageText.textContent =
        telemetry.median_usage === null
          ? "No sample lies in a direction the envelopes cover."
          : `Driver usage of the envelope over ${telemetry.samples} samples: median ${pct(telemetry.median_usage)}, mean ${pct(telemetry.mean_usage)}, 95th percentile ${pct(telemetry.p95_usage)}, max ${pct(telemetry.max_usage)}; ${pct(telemetry.above_envelope_share)} of the samples beyond it.`;
    }
    const source = telemetry ? `${context.source} with measured ${telemetry.file}` : context.source;
    clear(holder2d).append(plotPanel(`g-g envelopes — ${name}`, { data, layout: ggLayout("", data) }, `gg-${name}`, { height: 620, testid: "gg-plot", context: { ...context, source } }));
  };
  const upload = el("input", { type: "file", accept: ".csv,text/csv", id: "measured-csv" });
  const uploadError = el("p", { class: "field-error", role: "alert", hidden: true, "data-testid": "measured-error" });
  upload.addEventListener("change", async () => {
    uploadError.hidden = true;
    if (!upload.files.length) return;
    const file = upload.files[0];
    try {
      // The service reads the log and computes the usage (cornerlab.telemetry), exactly as
      // `cornerlab gg --telemetry` does: one definition of columns, units and usage (issue 10).
      telemetry = { ...(await api.post("/api/telemetry/usage", { job_id: job.id, csv: await file.text() })), file: file.name };
      draw2d();
    } catch (error) {
      const message = error instanceof ApiError ? error.fieldErrors.map((e) => e.message).join("; ") || error.message : String(error.message ?? error);
      uploadError.textContent = `${file.name}: ${message}`;
      uploadError.hidden = false;
    }
  });
  container.append(
    el(
      "section",
      { class: "panel" },
      el("label", { for: upload.id }, "Measured g-g overlay (a logged CSV with ax, ay and speed columns; units as the command line reads them, e.g. ax_g, speed_kph) "),
      upload,
      uploadError,
      usageText,
    ),
    holder2d,
    plotPanel(`g-g-V surface — ${name}`, ggvFigure(result), `ggv-${name}`, { height: 620, testid: "ggv-plot", context }),
    envelopeTable(result),
  );
  draw2d();
}

function envelopeTable(result) {
  const rows = (result.envelopes ?? []).map((e) => {
    const ay = e.ay_mps2.filter((v) => v !== null);
    const ax = e.ax_mps2.filter((v) => v !== null);
    return [fmt(kph(e.speed_mps), 4), fmt(inG(Math.max(...ay))), fmt(inG(Math.max(...ax))), fmt(inG(Math.min(...ax)))];
  });
  return el(
    "section",
    { class: "panel" },
    el("h3", {}, "Envelope extremes"),
    table(["V [km/h]", "max ay [g]", "max ax [g]", "min ax [g]"], rows, { class: "grid", "data-testid": "envelope-table" }),
  );
}

function renderWt(container, result, setup, name, context) {
  const cases = breakdowns(result);
  const line = (label, pick, unit) => [label, ...cases.map(([, B]) => fmt(pick(B))), unit];
  const rows = [
    line("LLTD (front share)", (B) => B.lltd_front, ""),
    line("Roll angle", (B) => B.roll_deg, "deg"),
    line("Roll gradient", (B) => B.roll_gradient_deg_per_g, "deg/g"),
    line("Longitudinal transfer", (B) => B.longitudinal_transfer_N, "N"),
    line("Downforce front", (B) => B.aero?.downforce_front_N, "N"),
    line("Downforce rear", (B) => B.aero?.downforce_rear_N, "N"),
    line("Drag", (B) => B.aero?.drag_N, "N"),
    ...["front", "rear"].flatMap((axle) =>
      ["unsprung_N", "geometric_N", "elastic_N", "total_N"].map((key) => line(`${axle} ${key.replace("_N", "")}`, (B) => B[axle]?.[key], "N")),
    ),
    ...["FL", "FR", "RL", "RR"].map((wheel, w) => line(`Fz ${wheel}`, (B) => B.wheel_loads_N?.[w], "N")),
  ];
  const condition = result.condition ?? result.params ?? {};
  const trim = result.solver?.trim;
  const speedKph = condition.speed_mps !== undefined ? kph(condition.speed_mps) : condition.speed_kph;
  // DOM append() writes null as the text "null" (issue 15): only nodes that exist are added.
  const parts = [
    el(
      "p",
      { "data-testid": "wt-condition" },
      `At V ${fmt(speedKph, 4)} km/h, ay ${fmt(inG(condition.ay_mps2), 3)} g, ax ${fmt(inG(condition.ax_mps2 ?? 0), 3)} g.`,
      trim ? ` Solver's trimmed point: β ${fmt(trim.beta_deg, 3)} deg, δ ${fmt(trim.steer_deg, 3)} deg, u ${fmt(trim.throttle, 3)}` : "",
      result.solver_status ? ` (${result.solver_status}).` : "",
    ),
    result.solver
      ? null
      : el("p", { class: "error", "data-testid": "wt-no-solver" }, `The solver found no equilibrium at this condition (${result.solver_status ?? "no status"}); only the linear breakdown is shown.`),
    plotPanel(`Lateral load transfer per axle — ${name}`, transferBarsFigure(result), `wt-bars-${name}`, { height: 460, testid: "wt-bars", context }),
    el(
      "section",
      { class: "panel" },
      el("h3", {}, "Breakdown"),
      table(["Quantity", ...cases.map(([key]) => key), "Unit"], rows, { class: "grid", "data-testid": "wt-table" }),
    ),
    plotPanel(`Wheel loads — ${name}`, planViewFigure(result, setup), `wt-plan-${name}`, { height: 560, testid: "wt-plan", context }),
  ];
  container.append(...parts.filter(Boolean));
}

function renderHandling(container, result, name, context) {
  const gain = result.yaw_rate_gain ?? {};
  const gainFigure = {
    data: [
      { type: "scatter", mode: "lines+markers", name: "yaw-rate gain r/δ", x: (gain.speed_mps ?? []).map(kph), y: gain.gain_per_s ?? [] },
      { type: "scatter", mode: "lines", name: "neutral steer V/L", x: (gain.speed_mps ?? []).map(kph), y: gain.neutral_gain_per_s ?? [], line: { dash: "dash" } },
    ],
    layout: { xaxis: { title: { text: "V [km/h]" } }, yaxis: { title: { text: "r/δ [1/s]" } }, meta: { csv: { x: "speed_kph", y: "yaw_rate_gain_per_s" } } },
  };
  const circles = result.circular ?? [];
  const circleFigure = {
    data: circles.flatMap((circle, k) => [
      {
        type: "scatter",
        mode: "lines+markers",
        name: `R = ${fmt(circle.radius_m, 4)} m`,
        x: circle.ay_mps2.map(inG),
        y: circle.steer_deg,
        customdata: circle.speed_mps.map((v, i) => [kph(v), circle.handwheel_deg?.[i] ?? null]),
        meta: { columns: ["speed_kph", "handwheel_deg"] },
        hovertemplate: "ay %{x:.3f} g, δ %{y:.2f} deg<br>V %{customdata[0]:.1f} km/h, handwheel %{customdata[1]:.1f} deg<extra></extra>",
        line: { color: COLORS[k % COLORS.length] },
      },
      {
        type: "scatter",
        mode: "lines",
        name: `R = ${fmt(circle.radius_m, 4)} m Ackermann L/R`,
        x: [0, inG(Math.max(...circle.ay_mps2))],
        y: [circle.ackermann_steer_deg, circle.ackermann_steer_deg],
        line: { color: COLORS[k % COLORS.length], dash: "dot" },
      },
    ]),
    layout: { xaxis: { title: { text: "ay [g]" } }, yaxis: { title: { text: "mean road-wheel steer δ [deg]" } }, meta: { csv: { x: "ay_g", y: "steer_deg" } } },
  };
  const staticLoads = result.static?.wheel_loads_N ?? [];
  container.append(
    el(
      "section",
      { class: "panel" },
      el("h3", {}, "Single-track summary (linear range)"),
      metricsTable(result.metrics, "handling-metrics"),
      staticLoads.length ? el("p", {}, `Static wheel loads FL, FR, RL, RR: ${staticLoads.map((v) => fmt(v, 4)).join(", ")} N.`) : null,
    ),
    plotPanel(`Steady-state circular test — ${name}`, circleFigure, `circular-${name}`, { height: 480, testid: "circular-plot", context }),
    plotPanel(`Yaw-rate gain — ${name}`, gainFigure, `yaw-gain-${name}`, { height: 420, testid: "gain-plot", context }),
  );
}

function renderSweep(container, result, name, context) {
  const unit = unitOfPath(result.parameter) ?? "";
  const xs = result.values.map((v) => (unit ? toDisplay(v, unit) : v));
  const metricNames = Object.keys(result.metrics ?? {}).filter((key) => !(key.endsWith("_g") && `${key.slice(0, -2)}_mps2` in result.metrics));
  const choice = el(
    "select",
    { id: "sweep-metric" },
    metricNames.map((key) => el("option", { value: key, selected: key === "max_trim_ay_mps2" }, describeMetric(key, 0).label)),
  );
  const holder = el("div");
  const xTitle = `${labelOfPath(result.parameter)}${unit ? ` [${unit}]` : ""}`;
  const draw = () => {
    const key = choice.value;
    const described = describeMetric(key, 0);
    const figure = {
      data: [
        {
          type: "scatter",
          mode: "lines+markers",
          name: described.label,
          x: xs,
          y: result.metrics[key].map((v) => (v === null ? null : describeMetric(key, v).value)),
          customdata: (result.summary?.converged_share ?? []).map((c) => [100 * c]),
          meta: { columns: ["converged_percent"] },
          hovertemplate: `%{x}: %{y:.4g} ${described.unit}<br>%{customdata[0]:.0f} % of the grid converged<extra></extra>`,
        },
      ],
      layout: {
        xaxis: { title: { text: escapeForPlotly(xTitle) } },
        yaxis: { title: { text: `${described.label}${described.unit ? ` [${described.unit}]` : ""}` } },
      },
    };
    clear(holder).append(plotPanel(`${described.label} against ${labelOfPath(result.parameter)} — ${name}`, figure, `sweep-${key}`, { height: 460, testid: "sweep-plot", context }));
  };
  choice.addEventListener("change", draw);
  const rows = metricNames.map((key) => {
    const described = describeMetric(key, 0);
    return [described.label, ...result.metrics[key].map((v) => fmt(describeMetric(key, v).value)), described.unit];
  });
  container.append(
    el("div", { class: "toolbar" }, el("label", { for: choice.id }, "Metric "), choice),
    holder,
    el(
      "section",
      { class: "panel" },
      el("h3", {}, "YMD metrics per value"),
      table(["Metric", ...xs.map((x) => `${fmt(x, 6)}${unit ? ` ${unit}` : ""}`), "Unit"], rows, { class: "grid", "data-testid": "sweep-table" }),
    ),
  );
  draw();
}

const COLORS = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00"];

/** #/results/:jobId */
export async function renderResult(view, jobId) {
  const job = await api.get(`/api/jobs/${jobId}`);
  if (!hasResult(job)) {
    clear(view).append(el("section", { class: "panel" }, el("h2", {}, `Job #${jobId}: ${job.status}`), job.error ? el("p", { class: "error" }, job.error) : null));
    return;
  }
  const [result, revision] = await Promise.all([
    api.get(`/api/jobs/${jobId}/result`),
    api.get(`/api/setups/${job.setup_id}/revisions/${job.revision}`),
  ]);
  const setup = revision.setup;
  const name = `${revision.name ?? setup?.name ?? "setup"} r${job.revision}`;
  const kind = result.kind ?? job.kind;
  const body = el("div", { "data-testid": `result-${kind}` });
  clear(view).append(
    el(
      "section",
      { class: "panel" },
      el("h2", {}, `${kindTitle(kind)} — `, el("span", {}, name)),
      el("p", { "data-testid": "result-conditions" }, conditionsText(job.params)),
      provenance(job, result, revision.name),
      partialNote(job, result),
    ),
    body,
  );
  renderResultBody(body, kind, result, setup, name, job);
}

/** What a result's exports say about it: setup, conditions, solver, job. */
export function exportContext(job, result, name) {
  return {
    setup: `${name} (setup ${job.setup_id})`,
    conditions: conditionsText(job.params),
    solver: result.solver_version,
    source: `job ${job.id}`,
  };
}

/**
 * Draw the viewer of one result into `body`.
 * @param {HTMLElement} body
 * @param {string} kind "ymd", "gg", "wt", "handling", "sweep", "lap", "study" or "optimise".
 * @param {Object} result the result JSON (SPEC §7).
 * @param {Object|null} setup the setup revision's body (C_N, plan view).
 * @param {string} name label of the result in titles and legends.
 * @param {Object} job the job (JobPublic) the result belongs to.
 */
export function renderResultBody(body, kind, result, setup, name, job) {
  const context = exportContext(job, result, name);
  if (kind === "ymd") renderYmd(body, result, setup, name, context);
  else if (kind === "gg") renderGg(body, result, name, context, job);
  else if (kind === "wt") renderWt(body, result, setup, name, context);
  else if (kind === "handling") renderHandling(body, result, name, context);
  else if (kind === "sweep") renderSweep(body, result, name, context);
  else if (kind === "lap") renderLap(body, result, name, context);
  else if (kind === "study") renderStudy(body, result, name, context);
  else if (kind === "optimise") renderOptimise(body, result, setup, name, context, job);
  else body.append(el("pre", {}, JSON.stringify(result, null, 1)));
}
