// Comparison of two or more results (a debrief): their run conditions checked first, overlays
// that keep every setup visible, Δ plots, metric deltas against a chosen reference, the setup
// differences and a link to the setup sheets; and a one-step "run and compare".

import { ApiError, api } from "../api.js";
import { conditionsText } from "../conditions.js";
import { clear, el, escapeForPlotly, setStatus, table } from "../dom.js";
import { describeMetric, metricRank } from "../metrics.js";
import { plotPanel } from "../plot-panel.js";
import { envelopeDifference, ggLayout, ggTraces } from "../plots/gg.js";
import { wtCompareFigures } from "../plots/wt.js";
import { limitRegion, unionRegion, ymdLayout, ymdTraces } from "../plots/ymd.js";
import { labelOfPath, unitOfPath } from "../setup-fields.js";
import { fmt, fromG, inG, kph, parseDecimal, parseList, toDisplay } from "../units.js";
import { parameterText } from "./library.js";
import { lapComparison } from "./compare-lap.js";
import { zoomButtons } from "./result.js";
import { followJob, jobsBrowser } from "./run.js";

// Okabe–Ito colours: distinct for colour-blind readers too.
export const COMPARE_COLORS = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442"];
const DASHES = ["solid", "dash", "dot", "dashdot", "longdash"];

const colorOf = (k) => COMPARE_COLORS[k % COMPARE_COLORS.length];

/** A delta as text: sign, the metric's display unit, 4 significant digits; 0 exactly as "0". */
function deltaText(key, delta) {
  if (typeof delta !== "number") return "–";
  if (delta === 0) return "0";
  const value = describeMetric(key, delta).value;
  // Plain decimals (0.0002329, not 2.329e-4): deltas below the resolution are 0 already.
  return `${value > 0 ? "+" : ""}${String(Number(value.toPrecision(4)))}`;
}

function metricDeltaTable(compare, labels, referenceIndex) {
  const all = compare.metrics ?? {};
  const entries = Object.entries(all)
    .filter(([, m]) => m.values.some((v) => typeof v === "number"))
    // `x_g` repeats `x_mps2`, which is shown in g already.
    .filter(([key]) => !(key.endsWith("_g") && `${key.slice(0, -2)}_mps2` in all))
    .sort(([a], [b]) => metricRank(a) - metricRank(b));
  const others = labels.map((_, k) => k).filter((k) => k !== referenceIndex);
  const mark = compare.comparable ? "" : " *";
  const headers = [
    "Metric",
    ...labels.map((l, k) => (k === referenceIndex ? `${l} (reference)` : l)),
    ...others.map((k) => `Δ ${labels[k]}${mark}`),
    ...others.map((k) => `Δ % ${labels[k]}${mark}`),
    "Unit",
  ];
  const rows = entries.map(([key, m]) => {
    const { label, unit } = describeMetric(key, 0);
    const show = (v) => (typeof v === "number" ? fmt(describeMetric(key, v).value) : "–");
    const verdict = (k) => m.better?.[k] ?? null;
    const cls = (k) => `num ${verdict(k) ?? "neutral"}${m.comparable === false ? " not-comparable" : ""}`;
    const title = (k) => {
      const parts = [];
      if (verdict(k) === "better" || verdict(k) === "worse") parts.push(`${verdict(k)} than the reference`);
      if (verdict(k) === null) parts.push("no better or worse direction (a balance metric)");
      if (m.comparable === false) parts.push("between different run conditions");
      return parts.join("; ");
    };
    return el(
      "tr",
      { "data-metric": key },
      el("th", { scope: "row" }, label),
      m.values.map((v, k) => el("td", { class: `num${k === referenceIndex ? " reference" : ""}` }, show(v))),
      others.map((k) => el("td", { class: cls(k), title: title(k) }, deltaText(key, m.deltas[k]))),
      others.map((k) => {
        const percent = m.percent?.[k];
        const text = typeof percent === "number" ? (m.deltas[k] === 0 ? "0 %" : `${percent > 0 ? "+" : ""}${fmt(percent, 3)} %`) : "–";
        const sign = verdict(k) === "better" ? " ▲" : verdict(k) === "worse" ? " ▼" : "";
        return el("td", { class: cls(k), title: title(k) }, text, sign);
      }),
      el("td", {}, unit),
    );
  });
  return el(
    "div",
    {},
    table(headers, rows, { class: "grid deltas", "data-testid": "metric-deltas" }),
    el(
      "p",
      { class: "muted" },
      "Green ▲: better than the reference (more grip); red ▼: worse; uncoloured: balance metrics with no better direction. Differences below a metric's resolution are 0.",
      compare.comparable ? "" : " * The results ran under different conditions: these differences are not the setups' alone.",
    ),
  );
}

function numericDelta(path, values, referenceIndex, k) {
  const a = values[referenceIndex];
  const b = values[k];
  if (typeof a !== "number" || typeof b !== "number") return "";
  const unit = unitOfPath(path);
  if (unit === null) return b === a ? "0" : `${b - a > 0 ? "+" : ""}${fmt(b - a, 6)}`;
  const delta = toDisplay(b, unit) - toDisplay(a, unit);
  return `${delta > 0 ? "+" : ""}${fmt(Number(delta.toPrecision(10)), 6)}${unit ? ` ${unit}` : ""}`;
}

function parameterDiffTable(compare, labels, tyreNames, referenceIndex) {
  const entries = Object.entries(compare.parameters ?? {});
  if (!entries.length) return el("p", { class: "muted", "data-testid": "param-diff" }, "The setup revisions are identical.");
  const others = labels.map((_, k) => k).filter((k) => k !== referenceIndex);
  const rows = entries.map(([path, values]) =>
    el(
      "tr",
      { class: "changed" },
      el("th", { scope: "row" }, path),
      values.map((v, k) =>
        el("td", { class: k !== referenceIndex && JSON.stringify(v) !== JSON.stringify(values[referenceIndex]) ? "diff" : "" }, parameterText(path, v, tyreNames)),
      ),
      others.map((k) => el("td", { class: "num delta" }, numericDelta(path, values, referenceIndex, k))),
      el("td", { class: "muted" }, labelOfPath(path) === path ? "" : labelOfPath(path)),
    ),
  );
  return table(["Parameter", ...labels, ...others.map((k) => `Δ ${labels[k]}`), "Field"], rows, { class: "grid diff-table", "data-testid": "param-diff" });
}

function conditionsPanel(compare, labels, results) {
  const warnings = compare.warnings ?? [];
  // A lap's conditions may name its files by sha256 only (the same file under two names is the
  // same track); the names shown then come from the parameters its result was computed with.
  const named = (entry) => {
    const params = results[compare.jobs.indexOf(entry)]?.params ?? {};
    const names = {};
    for (const key of ["track_name", "measured_name"]) if (entry.conditions?.[key] === undefined && params[key] !== undefined) names[key] = params[key];
    return { ...entry.conditions, ...names };
  };
  const rows = compare.jobs.map((job, k) => [labels[k], job.kind, conditionsText(named(job)), job.solver_version ?? "?"]);
  return el(
    "section",
    { class: "panel", "data-testid": "compare-conditions" },
    el("h3", {}, "Run conditions"),
    warnings.length
      ? el(
          "div",
          { class: "warning", role: "alert", "data-testid": "condition-warnings" },
          el("strong", {}, `The results ran under different conditions (${warnings.map((w) => w.condition).join(", ")}): their differences are not the setups' alone.`),
          el("ul", {}, warnings.map((w) => el("li", { "data-condition": w.condition }, w.msg))),
        )
      : el("p", { class: "ok", "data-testid": "conditions-match" }, `Conditions match: ${conditionsText(named(compare.jobs[0]))}.`),
    table(["Result", "Kind", "Conditions", "Solver"], rows, { class: "grid" }),
  );
}

/** ΔN against ay at equal β and δ, each result less the reference, along its iso-β lines. */
function deltaYmdFigure(results, jobs, labels, referenceIndex, indices) {
  const reference = results[referenceIndex];
  const same = (a, b) => JSON.stringify(a) === JSON.stringify(b);
  const traces = [];
  const skipped = [];
  for (const k of indices) {
    if (k === referenceIndex) continue;
    const other = results[k];
    if (!same(other.grid.beta_deg, reference.grid.beta_deg) || !same(other.grid.steer_deg, reference.grid.steer_deg)) {
      skipped.push(labels[k]);
      continue;
    }
    const label = escapeForPlotly(labels[k]);
    reference.grid.beta_deg.forEach((beta, i) => {
      const x = [];
      const y = [];
      const customdata = [];
      reference.grid.steer_deg.forEach((steer, j) => {
        const ok = reference.points.converged?.[i]?.[j] && other.points.converged?.[i]?.[j];
        const n0 = reference.points.yaw_moment_Nm[i][j];
        const n1 = other.points.yaw_moment_Nm[i][j];
        if (!ok || n0 === null || n1 === null) {
          x.push(null);
          y.push(null);
          customdata.push(null);
          return;
        }
        x.push(inG(reference.points.ay_mps2[i][j]));
        y.push(n1 - n0);
        customdata.push([beta, steer, inG(other.points.ay_mps2[i][j])]);
      });
      traces.push({
        type: "scatter",
        mode: "lines+markers",
        name: i === 0 ? "ΔN along iso-β" : `β = ${fmt(beta, 3)}°`,
        showlegend: i === 0,
        x,
        y,
        customdata,
        meta: { columns: ["beta_deg", "steer_deg", "ay_other_g"], label: `${labels[k]} − reference, β = ${fmt(beta, 3)}°`, job: jobs[k].id },
        hovertemplate: `${label} − reference<br>β %{customdata[0]:.2f}°, δ %{customdata[1]:.2f}°<br>ay (reference) %{x:.3f} g, ΔN %{y:.0f} N·m<extra></extra>`,
        line: { color: colorOf(k), width: 1.5 },
        marker: { size: 4, color: colorOf(k) },
        opacity: 0.8,
        legendgroup: label,
        legendgrouptitle: { text: label },
        connectgaps: false,
      });
    });
  }
  return {
    skipped,
    figure: {
      data: traces,
      layout: {
        xaxis: { title: { text: "ay of the reference [g]" }, zeroline: true },
        yaxis: { title: { text: "ΔN = N − N_reference [N·m]" }, zeroline: true, zerolinewidth: 2 },
        hovermode: "closest",
        legend: { font: { size: 10 }, groupclick: "togglegroup" },
        meta: { csv: { x: "ay_reference_g", y: "delta_yaw_moment_Nm" } },
      },
    },
  };
}

/** The difference of each g-g result's envelope and the reference's, at the speeds both have. */
function deltaGgFigure(results, jobs, labels, referenceIndex, indices) {
  const reference = results[referenceIndex];
  const traces = [];
  for (const k of indices) {
    if (k === referenceIndex) continue;
    const label = escapeForPlotly(labels[k]);
    (results[k].envelopes ?? []).forEach((envelope) => {
      const s = (reference.envelopes ?? []).findIndex((e) => Math.abs(e.speed_mps - envelope.speed_mps) < 1e-6);
      if (s < 0) return;
      const { theta_deg: theta, delta_g: delta } = envelopeDifference(reference.envelopes[s], envelope);
      const speed = `${fmt(kph(envelope.speed_mps), 4)} km/h`;
      traces.push({
        type: "scatter",
        mode: "lines+markers",
        name: speed,
        x: theta,
        y: delta,
        meta: { label: `${labels[k]} − reference, ${speed}`, job: jobs[k].id },
        hovertemplate: `${label} − reference, ${speed}<br>direction %{x:.0f}°: Δ %{y:.3f} g<extra></extra>`,
        line: { color: colorOf(k), dash: DASHES[s % DASHES.length] },
        marker: { size: 4, color: colorOf(k) },
        legendgroup: label,
        legendgrouptitle: { text: label },
        connectgaps: false,
      });
    });
  }
  return {
    data: traces,
    layout: {
      xaxis: { title: { text: "direction θ = atan2(ax, ay) [deg] (−90 braking, 0 cornering, +90 drive)" }, zeroline: true, dtick: 30 },
      yaxis: { title: { text: "Δ envelope radius [g]" }, zeroline: true, zerolinewidth: 2 },
      hovermode: "closest",
      legend: { font: { size: 10 }, groupclick: "togglegroup" },
      meta: { csv: { x: "direction_deg", y: "delta_radius_g" } },
    },
  };
}

async function renderComparison(container, ids, requestedReference) {
  const reference = ids.includes(requestedReference) ? requestedReference : ids[0];
  const compare = await api.get(`/api/compare?jobs=${ids.join(",")}&reference=${reference}`);
  const jobs = compare.jobs;
  const referenceIndex = jobs.findIndex((job) => job.id === compare.reference);
  const [results, revisions, tyres] = await Promise.all([
    Promise.all(jobs.map((job) => api.get(`/api/jobs/${job.id}/result`))),
    Promise.all(jobs.map((job) => api.get(`/api/setups/${job.setup_id}/revisions/${job.revision}`))),
    api.all("/api/tyres"),
  ]);
  const tyreNames = new Map(tyres.map((t) => [t.sha256, t.filename]));
  const labels = jobs.map((job) => `${job.setup_name} r${job.revision} (#${job.id})`);
  const plots = [];
  const context = {
    setup: labels.map((l, k) => (k === referenceIndex ? `${l} (reference)` : l)).join("; "),
    conditions: compare.comparable
      ? conditionsText(jobs[0].conditions)
      : `conditions differ (${compare.warnings.map((w) => w.condition).join(", ")})`,
    solver: [...new Set(jobs.map((j) => j.solver_version))].join(", "),
    source: `comparison of jobs ${ids.join(", ")}`,
  };

  const setVisible = (jobId, visible) => {
    for (const plot of plots) {
      if (!plot.data) continue;
      const indices = plot.data.map((trace, i) => [trace, i]).filter(([trace]) => trace.meta?.job === jobId).map(([, i]) => i);
      if (indices.length) window.Plotly.restyle(plot, { visible }, indices);
    }
  };
  const legend = el(
    "ul",
    { class: "legend", "data-testid": "compare-legend" },
    jobs.map((job, k) =>
      el(
        "li",
        {},
        el("input", {
          type: "checkbox",
          checked: true,
          "aria-label": `show ${labels[k]}`,
          "data-toggle-job": job.id,
          onchange: (event) => setVisible(job.id, event.target.checked),
        }),
        el("span", { class: "swatch", style: `background:${colorOf(k)}` }),
        el("a", { href: `#/results/${job.id}` }, labels[k]),
        ` — ${job.kind} `,
        el(
          "label",
          { class: "inline" },
          el("input", {
            type: "radio",
            name: "reference",
            checked: k === referenceIndex,
            "aria-label": `reference ${labels[k]}`,
            onchange: () => {
              location.hash = `#/compare?jobs=${ids.join(",")}&reference=${job.id}`;
            },
          }),
          " reference",
        ),
      ),
    ),
  );
  const sheetLink = el(
    "a",
    { class: "button", href: `#/sheets?revisions=${jobs.map((job) => `${job.setup_id}:${job.revision}`).join(",")}`, "data-testid": "open-sheets" },
    "Setup sheets",
  );
  container.append(
    el(
      "section",
      { class: "panel" },
      el("div", { class: "panel-head" }, el("h2", {}, "Comparison"), el("div", { class: "toolbar" }, sheetLink)),
      el("p", { class: "muted" }, "Untick a result to hide it in every plot; the reference is what the deltas are taken against."),
      legend,
    ),
    conditionsPanel(compare, labels, results),
  );
  const drawn = (plot) => plots.push(plot);
  // Each trace knows its job (for the toggles); the legend lists the setups in the page's order
  // whatever order they are drawn in.
  const tag = (traces, k) => traces.map((trace) => ({ ...trace, legendrank: 1000 + k, meta: { ...(trace.meta ?? {}), job: jobs[k].id } }));

  const ymd = jobs.map((job, k) => k).filter((k) => jobs[k].kind === "ymd");
  if (ymd.length) {
    // C_N only when every setup's mass and wheelbase are known; otherwise all in N·m.
    const allCoefficient = ymd.every((k) => ymdTraces(results[k], { setup: revisions[k].setup, yAxis: "cn", label: labels[k] }).usesCoefficient);
    const yAxis = allCoefficient ? "cn" : "n";
    const traces = [];
    // The reference is drawn last, on top, with wider lines; β/δ values label its line ends.
    for (const k of [...ymd.filter((k) => k !== referenceIndex), ...ymd.filter((k) => k === referenceIndex)]) {
      const { traces: t } = ymdTraces(results[k], {
        setup: revisions[k].setup,
        yAxis,
        label: labels[k],
        color: colorOf(k),
        legendgroup: labels[k],
        compare: true,
        lineLabels: k === referenceIndex,
        width: k === referenceIndex ? 2.2 : 1.5,
      });
      traces.push(...tag(t, k));
    }
    let plot = null;
    const region = () => unionRegion(ymd.map((k) => limitRegion(results[k], { setup: revisions[k].setup, yAxis })));
    const panel = plotPanel("YMD overlay", { data: traces, layout: ymdLayout(allCoefficient) }, "ymd-compare", {
      height: 680,
      testid: "compare-ymd",
      context,
      tools: zoomButtons(() => plot, region),
      onDrawn: drawn,
    });
    plot = panel.querySelector(".plot");
    container.append(panel);
    if (ymd.length >= 2 && ymd.includes(referenceIndex)) {
      const { figure, skipped } = deltaYmdFigure(results, jobs, labels, referenceIndex, ymd);
      if (figure.data.length) {
        container.append(plotPanel("ΔN against ay at equal β and δ (result − reference)", figure, "ymd-delta", { height: 520, testid: "compare-ymd-delta", context, onDrawn: drawn }));
      }
      if (skipped.length) container.append(el("p", { class: "muted" }, `No ΔN plot for ${skipped.join(", ")}: another β/δ grid than the reference.`));
    }
  }
  const gg = jobs.map((job, k) => k).filter((k) => jobs[k].kind === "gg");
  if (gg.length) {
    const traces = [];
    for (const k of gg) {
      results[k].envelopes.forEach((envelope, s) => {
        const single = { ...results[k], envelopes: [envelope] };
        traces.push(...tag(ggTraces(single, { label: labels[k], color: colorOf(k), dash: DASHES[s % DASHES.length], showLimits: false, legendgroup: labels[k], compare: true }), k));
      });
    }
    container.append(plotPanel("g-g envelope overlay (line style = speed)", { data: traces, layout: ggLayout("", traces) }, "gg-compare", { height: 640, testid: "compare-gg", context, onDrawn: drawn }));
    if (gg.length >= 2 && gg.includes(referenceIndex)) {
      const figure = deltaGgFigure(results, jobs, labels, referenceIndex, gg);
      if (figure.data.length) {
        container.append(plotPanel("Difference of the g-g envelopes (result − reference, same speed)", figure, "gg-delta", { height: 480, testid: "compare-gg-delta", context, onDrawn: drawn }));
      }
    }
  }
  const wt = jobs.map((job, k) => k).filter((k) => jobs[k].kind === "wt");
  if (wt.length) {
    const figures = wtCompareFigures(wt.map((k) => results[k]), wt.map((k) => escapeForPlotly(labels[k])), wt.map(colorOf));
    const tagFigure = (figure) => ({ ...figure, data: figure.data.map((trace, n) => ({ ...trace, meta: { ...trace.meta, job: jobs[wt[n]].id } })) });
    container.append(
      plotPanel("Lateral load-transfer distribution (front share)", tagFigure(figures.lltd), "wt-lltd-compare", { height: 420, testid: "compare-wt-lltd", context, onDrawn: drawn }),
      plotPanel("Wheel loads", tagFigure(figures.loads), "wt-loads-compare", { height: 420, testid: "compare-wt-loads", context, onDrawn: drawn }),
    );
  }
  const laps = jobs.map((job, k) => k).filter((k) => jobs[k].kind === "lap");
  if (laps.length) {
    // Deltas against the reference when it is a lap, else against the first lap.
    const lapReference = laps.includes(referenceIndex) ? referenceIndex : laps[0];
    lapComparison({ container, results, labels, referenceIndex: lapReference, laps, context, colorOf, tag, drawn });
  }
  container.append(
    el(
      "section",
      { class: "panel" },
      el("h3", {}, `Metric deltas against ${labels[referenceIndex]}`),
      metricDeltaTable(compare, labels, referenceIndex),
    ),
    el("section", { class: "panel" }, el("h3", {}, "Setup parameter differences"), parameterDiffTable(compare, labels, tyreNames, referenceIndex)),
  );
}

function runAndCompare(setups, container) {
  const kind = el("select", { id: "rc-kind" }, el("option", { value: "ymd" }, "Yaw moment diagram"), el("option", { value: "gg" }, "g-g-V envelopes"), el("option", { value: "wt" }, "Weight transfer"));
  const speed = el("input", { type: "text", id: "rc-speed", value: "100", inputmode: "decimal" });
  // A YMD is at one speed; g-g-V envelopes are worth a few.
  kind.addEventListener("change", () => {
    speed.value = kind.value === "gg" ? "60, 100, 160" : "100";
  });
  const steps = el("input", { type: "number", id: "rc-count", value: "17", min: "3", step: "1" });
  // One box per revision, so revisions of one setup (a session's changes) can be compared; the
  // latest revision of the first two setups is ticked.
  const picks = setups.map((s, k) =>
    el(
      "div",
      { class: "pick" },
      el("span", { class: "pick-name" }, s.name),
      Array.from({ length: s.revision }, (_, n) => n + 1).map((revision) =>
        el(
          "label",
          { class: "inline" },
          el("input", {
            type: "checkbox",
            value: `${s.id}:${revision}`,
            checked: k < 2 && revision === s.revision,
            "data-setup-id": s.id,
            "data-revision": revision,
            "aria-label": `${s.name} r${revision}`,
          }),
          ` r${revision}`,
        ),
      ),
    ),
  );
  const live = el("div", { "aria-live": "polite", "data-testid": "rc-live" });
  const error = el("p", { class: "field-error", role: "alert", hidden: true });
  const start = el("button", { type: "submit", class: "primary", id: "rc-start" }, "Run and compare");
  const form = el(
    "form",
    { class: "panel", novalidate: true, "data-testid": "run-and-compare" },
    el("h3", {}, "Run and compare setups"),
    el("p", { class: "muted" }, "Tick the setup revisions, choose what to compute, press the button: the comparison opens when every job is done, with the first ticked (the oldest revision of the first setup) as the reference, which the comparison lets you change."),
    el("div", { class: "picks" }, picks),
    el(
      "div",
      { class: "toolbar" },
      el("label", { for: kind.id }, "Computation "),
      kind,
      el("label", { for: speed.id }, " Speed(s) [km/h] "),
      speed,
      el("label", { for: steps.id }, " YMD β/δ points (−8..8 deg) "),
      steps,
      start,
    ),
    error,
    live,
  );
  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    error.hidden = true;
    const chosen = [...form.querySelectorAll("input[data-revision]:checked")].map((box) => {
      const setup = setups.find((s) => s.id === Number(box.dataset.setupId));
      return { id: setup.id, name: `${setup.name} r${box.dataset.revision}`, revision: Number(box.dataset.revision) };
    });
    if (chosen.length < 2) {
      error.textContent = "Tick at least two setup revisions.";
      error.hidden = false;
      return;
    }
    const parsed = kind.value === "gg" ? parseList(speed.value) : (({ value, error: e }) => ({ values: [value], error: e }))(parseDecimal(speed.value));
    if (parsed.error) {
      error.textContent = `Speed: ${parsed.error}`;
      error.hidden = false;
      return;
    }
    const speeds = parsed.values;
    const count = steps.valueAsNumber;
    const params =
      kind.value === "ymd"
        ? { speed_kph: speeds[0], beta_deg: { start: -8, stop: 8, count }, steer_deg: { start: -8, stop: 8, count }, tangential_accel_mps2: 0 }
        : kind.value === "gg"
          ? { speed_kph: speeds }
          : { speed_kph: speeds[0], ay_mps2: fromG(1), ax_mps2: 0 };
    start.disabled = true;
    clear(live);
    try {
      const jobs = [];
      for (const setup of chosen) {
        jobs.push(await api.post("/api/jobs", { setup_id: setup.id, revision: setup.revision, kind: kind.value, params }));
      }
      const states = new Map(jobs.map((job) => [job.id, job]));
      const lines = new Map(
        jobs.map((job, k) => {
          const line = el("div", { class: "job-row" }, `${chosen[k].name}: queued`);
          live.append(line);
          return [job.id, line];
        }),
      );
      jobs.forEach((job, k) =>
        followJob(job.id, (update) => {
          states.set(job.id, update);
          const done = Math.round((update.grid_points ?? job.grid_points ?? 0) * (update.progress ?? 0));
          lines.get(job.id).textContent = `${chosen[k].name}: ${update.status} ${Math.round(100 * (update.progress ?? 0))} % (${done} of ${update.grid_points ?? job.grid_points} points)${update.error ? ` — ${update.error}` : ""}`;
          const all = [...states.values()];
          if (all.every((s) => ["done", "failed", "cancelled"].includes(s.status))) {
            start.disabled = false;
            const finished = jobs.filter((j) => states.get(j.id).status === "done").map((j) => j.id);
            if (finished.length >= 2) location.hash = `#/compare?jobs=${finished.join(",")}`;
            else setStatus("Fewer than two jobs finished: nothing to compare", "error");
          }
        }),
      );
    } catch (failure) {
      start.disabled = false;
      error.textContent = failure instanceof ApiError ? failure.message : String(failure);
      error.hidden = false;
    }
  });
  container.append(form);
}

/** #/compare[?jobs=1,2[&reference=2]] */
export async function renderCompare(view, query) {
  const ids = (query.get("jobs") ?? "").split(",").map((s) => Number(s.trim())).filter((n) => Number.isInteger(n) && n > 0);
  clear(view);
  if (ids.length >= 2) {
    await renderComparison(view, ids, Number(query.get("reference")));
    return;
  }
  const setups = await api.all("/api/setups");
  runAndCompare(setups, view);
  const names = new Map(setups.map((s) => [s.id, s.name]));
  view.append(el("section", { class: "panel" }, el("h3", {}, "Or pick existing results"), await jobsBrowser({ status: "done", names, compare: true })));
}
