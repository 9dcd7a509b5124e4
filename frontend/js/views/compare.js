// Comparison of two or more results: overlaid YMDs and envelopes, metric deltas, parameter diff;
// and a one-step "run and compare" for setups that have no results yet.

import { ApiError, api } from "../api.js";
import { clear, el, setStatus, table } from "../dom.js";
import { describeMetric } from "../metrics.js";
import { plotPanel } from "../plot-panel.js";
import { ggLayout, ggTraces } from "../plots/gg.js";
import { ymdLayout, ymdTraces } from "../plots/ymd.js";
import { fmt } from "../units.js";
import { parameterText } from "./library.js";
import { followJob, jobsTable } from "./run.js";

// Okabe–Ito colours: distinct for colour-blind readers too.
export const COMPARE_COLORS = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442"];
const DASHES = ["solid", "dash", "dot", "dashdot", "longdash"];

function metricDeltaTable(compare, labels) {
  const all = compare.metrics ?? {};
  const entries = Object.entries(all)
    .filter(([, m]) => m.values.some((v) => typeof v === "number"))
    // `x_g` repeats `x_mps2`, which is shown in g already.
    .filter(([key]) => !(key.endsWith("_g") && `${key.slice(0, -2)}_mps2` in all));
  const headers = ["Metric", ...labels.map((l, k) => (k === 0 ? `${l} (reference)` : l)), ...labels.slice(1).map((l) => `Δ ${l}`), "Unit"];
  const rows = entries.map(([key, m]) => {
    const { label, unit } = describeMetric(key, 0);
    const show = (v) => (typeof v === "number" ? fmt(describeMetric(key, v).value) : "–");
    return el(
      "tr",
      {},
      el("th", { scope: "row" }, label),
      m.values.map((v) => el("td", { class: "num" }, show(v))),
      m.deltas.slice(1).map((d) =>
        el("td", { class: `num ${typeof d === "number" && d !== 0 ? (d > 0 ? "up" : "down") : ""}` }, typeof d === "number" ? `${d > 0 ? "+" : ""}${show(d)}` : "–"),
      ),
      el("td", {}, unit),
    );
  });
  return table(headers, rows, { class: "grid", "data-testid": "metric-deltas" });
}

function parameterDiffTable(compare, labels, tyreNames) {
  const entries = Object.entries(compare.parameters ?? {});
  if (!entries.length) return el("p", { class: "muted", "data-testid": "param-diff" }, "The setup revisions are identical.");
  const rows = entries.map(([path, values]) =>
    el(
      "tr",
      { class: "changed" },
      el("th", { scope: "row" }, path),
      values.map((v, k) => el("td", { class: k > 0 && JSON.stringify(v) !== JSON.stringify(values[0]) ? "diff" : "" }, parameterText(path, v, tyreNames))),
    ),
  );
  return table(["Parameter", ...labels], rows, { class: "grid diff-table", "data-testid": "param-diff" });
}

async function renderComparison(container, ids) {
  const compare = await api.get(`/api/compare?jobs=${ids.join(",")}`);
  const jobs = compare.jobs;
  const [results, revisions, tyres] = await Promise.all([
    Promise.all(jobs.map((job) => api.get(`/api/jobs/${job.id}/result`))),
    Promise.all(jobs.map((job) => api.get(`/api/setups/${job.setup_id}/revisions/${job.revision}`))),
    api.get("/api/tyres"),
  ]);
  const tyreNames = new Map((tyres.data ?? tyres).map((t) => [t.sha256, t.filename]));
  const labels = jobs.map((job) => `${job.setup_name} r${job.revision} (#${job.id})`);
  const legend = el(
    "ul",
    { class: "legend" },
    jobs.map((job, k) =>
      el("li", {}, el("span", { class: "swatch", style: `background:${COMPARE_COLORS[k % COMPARE_COLORS.length]}` }), el("a", { href: `#/results/${job.id}` }, labels[k]), ` — ${job.kind}`),
    ),
  );
  container.append(el("section", { class: "panel" }, el("h2", {}, "Comparison"), legend));

  const ymd = jobs.map((job, k) => [job, k]).filter(([job]) => job.kind === "ymd");
  if (ymd.length) {
    // C_N only when every setup's mass and wheelbase are known; otherwise all in N·m.
    const traces = [];
    let allCoefficient = true;
    for (const [, k] of ymd) {
      const probe = ymdTraces(results[k], { setup: revisions[k].setup, yAxis: "cn", label: labels[k] });
      allCoefficient &&= probe.usesCoefficient;
    }
    for (const [, k] of ymd) {
      const { traces: t } = ymdTraces(results[k], {
        setup: revisions[k].setup,
        yAxis: allCoefficient ? "cn" : "n",
        label: labels[k],
        color: COMPARE_COLORS[k % COMPARE_COLORS.length],
        legendgroup: labels[k],
      });
      traces.push(...t);
    }
    container.append(plotPanel("YMD overlay", { data: traces, layout: ymdLayout(allCoefficient) }, "ymd-compare", { height: 680, testid: "compare-ymd" }));
  }
  const gg = jobs.map((job, k) => [job, k]).filter(([job]) => job.kind === "gg");
  if (gg.length) {
    const traces = [];
    for (const [, k] of gg) {
      const color = COMPARE_COLORS[k % COMPARE_COLORS.length];
      results[k].envelopes.forEach((envelope, s) => {
        const single = { ...results[k], envelopes: [envelope] };
        traces.push(...ggTraces(single, { label: labels[k], color, dash: DASHES[s % DASHES.length], showLimits: false, legendgroup: labels[k] }));
      });
    }
    container.append(plotPanel("g-g envelope overlay (line style = speed)", { data: traces, layout: ggLayout() }, "gg-compare", { height: 640, testid: "compare-gg" }));
  }
  container.append(
    el("section", { class: "panel" }, el("h3", {}, `Metric deltas against ${labels[0]}`), metricDeltaTable(compare, labels)),
    el("section", { class: "panel" }, el("h3", {}, "Setup parameter differences"), parameterDiffTable(compare, labels, tyreNames)),
  );
}

function runAndCompare(setups, container) {
  const kind = el("select", { id: "rc-kind" }, el("option", { value: "ymd" }, "Yaw moment diagram"), el("option", { value: "gg" }, "g-g-V envelopes"));
  const speed = el("input", { type: "text", id: "rc-speed", value: "100" });
  // A YMD is at one speed; g-g-V envelopes are worth a few.
  kind.addEventListener("change", () => {
    speed.value = kind.value === "gg" ? "60, 100, 160" : "100";
  });
  const steps = el("input", { type: "number", id: "rc-count", value: "17", min: "3", step: "1" });
  const boxes = setups.map((s, k) =>
    el("label", { class: "inline pick" }, el("input", { type: "checkbox", value: s.id, checked: k < 2, "data-setup-id": s.id }), ` ${s.name} (r${s.revision})`),
  );
  const live = el("div", { "aria-live": "polite", "data-testid": "rc-live" });
  const error = el("p", { class: "field-error", role: "alert", hidden: true });
  const start = el("button", { type: "submit", class: "primary", id: "rc-start" }, "Run and compare");
  const form = el(
    "form",
    { class: "panel", novalidate: true, "data-testid": "run-and-compare" },
    el("h3", {}, "Run and compare setups"),
    el("p", { class: "muted" }, "Tick the setups, choose what to compute, press the button: the comparison opens when every job is done."),
    el("div", { class: "picks" }, boxes),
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
    const chosen = setups.filter((s) => form.querySelector(`input[data-setup-id="${s.id}"]`).checked);
    if (chosen.length < 2) {
      error.textContent = "Tick at least two setups.";
      error.hidden = false;
      return;
    }
    const speeds = speed.value.split(",").map((s) => s.trim()).filter((s) => s !== "").map(Number);
    const count = steps.valueAsNumber;
    const params =
      kind.value === "ymd"
        ? { speed_kph: speeds[0], beta_deg: { start: -8, stop: 8, count }, steer_deg: { start: -8, stop: 8, count }, tangential_accel_mps2: 0 }
        : { speed_kph: speeds };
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
          lines.get(job.id).textContent = `${chosen[k].name}: ${update.status} ${Math.round(100 * (update.progress ?? 0))} %${update.error ? ` — ${update.error}` : ""}`;
          const all = [...states.values()];
          if (all.every((s) => ["done", "failed", "cancelled"].includes(s.status))) {
            start.disabled = false;
            const done = all.filter((s) => s.status === "done").map((s) => s.id);
            if (done.length >= 2) location.hash = `#/compare?jobs=${done.join(",")}`;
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

/** #/compare[?jobs=1,2] */
export async function renderCompare(view, query) {
  const ids = (query.get("jobs") ?? "").split(",").map((s) => s.trim()).filter(Boolean);
  clear(view);
  if (ids.length >= 2) {
    await renderComparison(view, ids);
    return;
  }
  const [setups, jobs] = await Promise.all([api.get("/api/setups"), api.get("/api/jobs?status=done")]);
  runAndCompare(setups.data ?? setups, view);
  const names = new Map((setups.data ?? setups).map((s) => [s.id, s.name]));
  view.append(
    el(
      "section",
      { class: "panel" },
      el("h3", {}, "Or pick existing results"),
      jobsTable((jobs.data ?? jobs).filter((j) => j.status === "done"), { compare: true, names }),
    ),
  );
}
