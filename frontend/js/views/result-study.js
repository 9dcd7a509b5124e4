// Viewers of studies and optimisations (SPEC §9). A study: a contour of any output over two
// parameters with constraint boundaries (a line for one; parallel coordinates and a scatter
// matrix for more), the sensitivities and the samples. An optimisation: the objective against
// evaluation, the best setup with its diff to the base, and "Store as new revision".

import { ApiError, api } from "../api.js";
import { append, clear, el, setStatus, table } from "../dom.js";
import { textInput } from "../form-controls.js";
import { describeMetric } from "../metrics.js";
import { plotPanel } from "../plot-panel.js";
import {
  contourFigure,
  historyFigure,
  lineFigure,
  outputTitle,
  outputValue,
  parallelFigure,
  parameterTitle,
  ranSamples,
  scatterMatrixFigure,
  sensitivityFigure,
} from "../plots/study.js";
import { parameterLabel, parameterToDisplay, parameterUnit } from "../study-names.js";
import { fmt, parseDecimal } from "../units.js";
import { diffTable } from "./library.js";

const MAX_ROWS = 200;
const SENSITIVITY_METHODS = [
  ["tornado", "one-at-a-time (tornado)"],
  ["regression", "regression (SRC)"],
  ["sobol", "Sobol indices"],
];

const outputText = (name, value) => {
  const shown = outputValue(name, value);
  return shown === null ? "–" : fmt(shown, 5);
};

const parameterText = (path, value) => {
  const unit = parameterUnit(path);
  return typeof value === "number" ? `${fmt(parameterToDisplay(path, value), 6)}${unit ? ` ${unit}` : ""}` : "–";
};

/** The samples (or evaluations) as CSV rows: SI values under their own names. */
function rowsCsv(rows, paths, outputs, extra = []) {
  return {
    columns: ["index", ...paths, ...outputs, ...extra.map(([column]) => column)],
    rows: rows.map((row, n) => [row.index ?? n, ...paths.map((p) => row.values?.[p]), ...outputs.map((o) => row.outputs?.[o]), ...extra.map(([, pick]) => pick(row))]),
  };
}

/**
 * Constraints typed in the study view: output, min and max in the output's display unit.
 * `onChange(constraints)` gets them in SI.
 */
function constraintEditor(outputs, changed) {
  const rows = el("div", { "data-testid": "study-constraints" });
  let count = 0;
  // Redraw only when the constraints change: a blur that commits the same text again would
  // otherwise rebuild the plots under a click on their buttons.
  let last = "[]";
  const onChange = (constraints) => {
    const text = JSON.stringify(constraints);
    if (text === last) return;
    last = text;
    changed(constraints);
  };
  const read = () =>
    [...rows.children]
      .map((row) => row.constraint())
      .filter((c) => c && (typeof c.min === "number" || typeof c.max === "number"));
  const add = () => {
    count += 1;
    const n = count;
    const output = el("select", { id: `sc-${n}-output`, "aria-label": `constraint ${n} output` }, outputs.map((name) => el("option", { value: name }, describeMetric(name, 0).label)));
    const min = textInput(`sc-${n}-min`, "", 7, { "aria-label": `constraint ${n} min` });
    const max = textInput(`sc-${n}-max`, "", 7, { "aria-label": `constraint ${n} max` });
    const unit = el("span", { class: "unit" });
    const error = el("span", { class: "field-error", role: "alert" });
    const row = el("div", { class: "toolbar" }, output, " between ", min, " and ", max, unit, error, el("button", { type: "button", onclick: () => { row.remove(); onChange(read()); } }, "Remove"));
    row.constraint = () => {
      const { factor, unit: shown } = describeMetric(output.value, 0);
      unit.textContent = shown;
      const low = parseDecimal(min.value);
      const high = parseDecimal(max.value);
      error.textContent = low.error ?? high.error ?? "";
      if (low.error || high.error) return null;
      const c = { output: output.value };
      if (low.value !== null) c.min = low.value / factor;
      if (high.value !== null) c.max = high.value / factor;
      return c;
    };
    for (const control of [output, min, max]) control.addEventListener("change", () => onChange(read()));
    rows.append(row);
    row.constraint();
  };
  return {
    node: el(
      "div",
      {},
      el("p", { class: "muted" }, "Constraints drawn on the plots (bounds in display units; a sample outside them is crossed):"),
      rows,
      el("button", { type: "button", id: "study-add-constraint", onclick: add }, "Add constraint"),
    ),
  };
}

function summaryText(result) {
  const s = result.summary ?? {};
  const parts = [`${s.samples ?? result.samples?.length ?? 0} samples (${result.design})`, `${s.done ?? 0} done`];
  if (s.missing_output) parts.push(`${s.missing_output} without an output`);
  if (s.failed) parts.push(`${s.failed} failed`);
  if (s.cancelled) parts.push(`${s.cancelled} not run (cancelled)`);
  parts.push(`${s.evaluations ?? "?"} analyses in all (base and one-at-a-time runs included)`, `ran on ${result.runner ?? "?"}`);
  return `${parts.join(" · ")}.`;
}

/**
 * Draw a study result.
 * @param {HTMLElement} container
 * @param {Object} result study result JSON.
 * @param {string} name the result's label.
 * @param {Object} context what the exports say.
 */
export function renderStudy(container, result, name, context) {
  const paths = result.parameters.map((p) => p.path);
  const outputs = result.outputs ?? [];
  const output = el("select", { id: "study-output" }, outputs.map((o) => el("option", { value: o }, outputTitle(o))));
  const method = el("select", { id: "study-sensitivity-method" });
  const available = SENSITIVITY_METHODS.filter(([key]) => outputs.some((o) => result.sensitivity?.[o]?.[key]));
  for (const [value, label] of available) method.append(el("option", { value }, label));
  let constraints = [];
  const plots = el("div");
  const sensitivityHolder = el("div");
  const samplesCsv = () => rowsCsv(result.samples ?? [], paths, outputs, [["status", (s) => s.status]]);
  const draw = () => {
    const chosen = output.value;
    const title = describeMetric(chosen, 0).label;
    clear(plots);
    if (paths.length === 2) {
      plots.append(plotPanel(`${title} over ${parameterLabel(paths[0])} and ${parameterLabel(paths[1])} — ${name}`, contourFigure(result, chosen, constraints), `study-contour-${chosen}`, { height: 600, testid: "study-contour", context, csv: samplesCsv }));
    } else if (paths.length === 1) {
      plots.append(plotPanel(`${title} against ${parameterLabel(paths[0])} — ${name}`, lineFigure(result, chosen), `study-line-${chosen}`, { height: 460, testid: "study-line", context }));
    } else {
      plots.append(
        plotPanel(`Parallel coordinates, coloured by ${title} — ${name}`, parallelFigure(result, chosen, constraints), `study-parcoords-${chosen}`, { height: 520, testid: "study-parcoords", context, csv: samplesCsv }),
        plotPanel(`Scatter matrix of the parameters and ${title} — ${name}`, scatterMatrixFigure(result, chosen, constraints), `study-splom-${chosen}`, { height: 720, testid: "study-splom", context, csv: samplesCsv }),
      );
    }
    drawSensitivity();
  };
  const drawSensitivity = () => {
    clear(sensitivityHolder);
    if (!method.value) {
      sensitivityHolder.append(el("p", { class: "muted" }, "No sensitivities: too few samples for a regression and no one-at-a-time runs."));
      return;
    }
    const chosen = output.value;
    const entry = result.sensitivity?.[chosen] ?? {};
    if (!entry[method.value]) {
      sensitivityHolder.append(el("p", { class: "muted", "data-testid": "study-sensitivity-missing" }, `No ${method.selectedOptions[0]?.textContent} for this output (Sobol needs a sampled design of 300 samples or more; a regression more samples than parameters + 1).`));
      return;
    }
    sensitivityHolder.append(
      plotPanel(`Sensitivity of ${describeMetric(chosen, 0).label}: ${method.selectedOptions[0].textContent} — ${name}`, sensitivityFigure(result, chosen, method.value), `study-sensitivity-${chosen}`, { height: 200 + 55 * paths.length, testid: "study-sensitivity", context }),
      sensitivityTable(result, chosen),
    );
  };
  output.addEventListener("change", draw);
  method.addEventListener("change", drawSensitivity);
  const editor = constraintEditor(outputs, (found) => {
    constraints = found;
    draw();
  });
  append(container, [
    el("section", { class: "panel", "data-testid": "study-summary" }, el("h3", {}, `Study of ${paths.length} parameter${paths.length === 1 ? "" : "s"} on ${result.analysis?.kind ?? "?"}`), el("p", {}, summaryText(result)), baseTable(result)),
    el("section", { class: "panel" }, el("div", { class: "toolbar" }, el("label", { for: output.id }, "Output "), output), editor.node),
    plots,
    el("section", { class: "panel" }, el("h3", {}, "Sensitivity"), el("div", { class: "toolbar" }, el("label", { for: method.id }, "Method "), method), sensitivityHolder),
    samplesTable(result, paths, outputs),
  ]);
  draw();
}

function baseTable(result) {
  const base = result.base ?? {};
  return table(
    ["", ...result.parameters.map((p) => parameterTitle(p.path)), ...(result.outputs ?? []).map(outputTitle)],
    [
      ["base setup", ...result.parameters.map((p) => fmt(parameterToDisplay(p.path, base.values?.[p.path]), 6)), ...(result.outputs ?? []).map((o) => outputText(o, base.outputs?.[o]))],
      ["range", ...result.parameters.map((p) => (Array.isArray(p.values) ? p.values.map((v) => fmt(parameterToDisplay(p.path, v), 5)).join(", ") : `${fmt(parameterToDisplay(p.path, p.min), 5)} … ${fmt(parameterToDisplay(p.path, p.max), 5)}`)), ...(result.outputs ?? []).map(() => "")],
    ],
    { class: "grid compact", "data-testid": "study-base" },
  );
}

function sensitivityTable(result, output) {
  const entry = result.sensitivity?.[output] ?? {};
  const rows = result.parameters.map((p) => {
    const bar = (entry.tornado ?? []).find((b) => b.path === p.path);
    return [
      parameterLabel(p.path),
      bar ? outputText(output, bar.low) : "–",
      bar ? outputText(output, bar.high) : "–",
      bar && typeof bar.effect === "number" ? fmt(describeMetric(output, bar.effect).value, 4) : "–",
      typeof entry.regression?.src?.[p.path] === "number" ? fmt(entry.regression.src[p.path], 3) : "–",
      typeof entry.sobol?.S1?.[p.path] === "number" ? fmt(entry.sobol.S1[p.path], 3) : "–",
      typeof entry.sobol?.ST?.[p.path] === "number" ? fmt(entry.sobol.ST[p.path], 3) : "–",
    ];
  });
  const unit = describeMetric(output, 0).unit;
  return el(
    "div",
    {},
    table(["Parameter", `at low end${unit ? ` [${unit}]` : ""}`, `at high end${unit ? ` [${unit}]` : ""}`, "effect (high − low)", "SRC", "Sobol S1", "Sobol ST"], rows, { class: "grid compact", "data-testid": "study-sensitivity-table" }),
    typeof entry.regression?.r2 === "number" ? el("p", { class: "muted" }, `Regression R² ${fmt(entry.regression.r2, 3)}: near 1 the response is nearly linear and SRC² is each parameter's share of the variance; lower, the ranking misses curvature or interactions.`) : null,
  );
}

function samplesTable(result, paths, outputs) {
  const samples = result.samples ?? [];
  const rows = samples.slice(0, MAX_ROWS).map((s, n) => [String(n), ...paths.map((p) => fmt(parameterToDisplay(p, s.values[p]), 6)), ...outputs.map((o) => outputText(o, s.outputs?.[o])), s.status]);
  return el(
    "section",
    { class: "panel" },
    el("h3", {}, "Samples"),
    table(["#", ...paths.map(parameterTitle), ...outputs.map(outputTitle), "status"], rows, { class: "grid compact", "data-testid": "study-samples" }),
    samples.length > MAX_ROWS ? el("p", { class: "muted" }, `The first ${MAX_ROWS} of ${samples.length} samples; the full result CSV has them all.`) : null,
    ranSamples(result).length < samples.length ? el("p", { class: "muted" }, `${samples.length - ranSamples(result).length} samples have no outputs (failed or not run).`) : null,
  );
}

/** "Store as new revision": the best setup stored on the job's setup (`POST /api/jobs/{id}/best-setup`). */
function storeBest(job, result) {
  const note = el("input", { type: "text", id: "store-best-note", size: 40, placeholder: "your note (the service adds how it was found)" });
  const outcome = el("p", { "data-testid": "store-best-result", "aria-live": "polite" });
  const button = el("button", { type: "button", class: "primary", "data-testid": "store-best" }, "Store as new revision");
  if (!result.best?.setup) {
    return el("p", { class: "muted" }, "The best values are analysis parameters only (no setup field changed): nothing to store as a revision.");
  }
  if (job.status !== "done") {
    button.disabled = true;
    outcome.textContent = "Only a finished optimisation can store its best setup.";
  }
  button.addEventListener("click", async () => {
    button.disabled = true;
    outcome.className = "";
    try {
      // Only what was given: both fields are optional in the contract.
      const body = {};
      const author = localStorage.getItem("cornerlab.author");
      if (author) body.author = author;
      if (note.value.trim()) body.note = note.value.trim();
      const stored = await api.post(`/api/jobs/${job.id}/best-setup`, body);
      const href = `#/setups/${stored.setup_id ?? job.setup_id}`;
      // Opened under the setup's own run panel, the link is the page's address: it reloads the
      // page (with the new revision in its history) instead of doing nothing.
      const reload = (event) => {
        if (location.hash !== href) return;
        event.preventDefault();
        window.dispatchEvent(new HashChangeEvent("hashchange"));
      };
      clear(outcome).append(
        `Stored as r${stored.revision} of `,
        el("a", { href, onclick: reload }, stored.name ?? `setup ${job.setup_id}`),
        ". ",
        el("span", { class: "muted" }, stored.note ?? ""),
      );
      setStatus(`Best setup of job ${job.id} stored as r${stored.revision}`);
    } catch (error) {
      outcome.className = "error";
      outcome.textContent = error instanceof ApiError ? error.message : String(error.message ?? error);
      button.disabled = error instanceof ApiError && error.status === 409;
    }
  });
  return el("div", { class: "toolbar" }, el("label", { for: note.id }, "Note "), note, button, outcome);
}

function bestPanel(result, baseSetup, job) {
  const best = result.best;
  if (!best) return el("section", { class: "panel" }, el("h3", {}, "Best"), el("p", {}, "No evaluation has the objective: nothing to show."));
  const name = result.objective.output;
  const base = result.base ?? {};
  const values = result.parameters.map((p) => {
    const from = base.values?.[p.path];
    const to = best.values?.[p.path];
    const delta = typeof from === "number" && typeof to === "number" ? parameterToDisplay(p.path, to) - parameterToDisplay(p.path, from) : null;
    const unit = parameterUnit(p.path);
    return [parameterLabel(p.path), parameterText(p.path, from), parameterText(p.path, to), delta === null ? "–" : `${delta > 0 ? "+" : ""}${fmt(Number(delta.toPrecision(10)), 6)}${unit ? ` ${unit}` : ""}`];
  });
  const outputs = Object.keys(best.outputs ?? {}).map((o) => [outputTitle(o), outputText(o, base.outputs?.[o]), outputText(o, best.outputs[o])]);
  const constraints = (best.constraints ?? []).map((c) => [
    outputTitle(c.output),
    typeof c.min === "number" ? outputText(c.output, c.min) : "–",
    typeof c.max === "number" ? outputText(c.output, c.max) : "–",
    outputText(c.output, c.value),
    el("span", { class: c.satisfied ? "ok" : "error" }, c.satisfied ? "holds" : "violated"),
  ]);
  const diff = best.setup && baseSetup ? diffTable([`r${job.revision} (base)`, "best"], [baseSetup, best.setup], "opt-best-diff", new Map(), { delta: true }) : null;
  const objective = outputText(name, best.outputs?.[name]);
  return el(
    "section",
    { class: "panel", "data-testid": "opt-best" },
    el("h3", {}, `Best: evaluation ${best.index}, ${describeMetric(name, 0).label} ${objective} ${describeMetric(name, 0).unit}`, best.feasible ? "" : " (no feasible point: the one nearest to feasibility)"),
    el(
      "div",
      { class: "side-by-side" },
      table(["Parameter", "base", "best", "Δ"], values, { class: "grid compact", "data-testid": "opt-best-values" }),
      table(["Output", "base", "best"], outputs, { class: "grid compact", "data-testid": "opt-best-outputs" }),
      constraints.length ? table(["Constraint", "min", "max", "best", ""], constraints, { class: "grid compact", "data-testid": "opt-best-constraints" }) : null,
    ),
    el("h4", {}, "Diff of the best setup to the base"),
    diff ?? el("p", { class: "muted" }, "No setup field changed."),
    best.note ? el("p", { class: "muted", "data-testid": "opt-best-note" }, best.note) : null,
    storeBest(job, result),
  );
}

/**
 * Draw an optimisation result.
 * @param {Object|null} baseSetup the job's setup revision (the base of the diff).
 * @param {Object} job the job (the store button posts to it).
 */
export function renderOptimise(container, result, baseSetup, name, context, job) {
  const s = result.summary ?? {};
  const paths = result.parameters.map((p) => p.path);
  const outputs = [...new Set((result.evaluations ?? []).flatMap((e) => Object.keys(e.outputs ?? {})))];
  const sense = result.objective.sense === "min" ? "minimise" : "maximise";
  const constraints = result.constraints ?? [];
  const rows = (result.evaluations ?? []).slice(0, MAX_ROWS).map((e) => [
    String(e.index),
    ...paths.map((p) => fmt(parameterToDisplay(p, e.values?.[p]), 6)),
    ...outputs.map((o) => outputText(o, e.outputs?.[o])),
    e.feasible ? "yes" : "no",
    e.status,
  ]);
  append(container, [
    el(
      "section",
      { class: "panel", "data-testid": "opt-summary" },
      el("h3", {}, `Optimisation (${result.method}): ${sense} ${describeMetric(result.objective.output, 0).label}`),
      el(
        "p",
        {},
        `${s.evaluations ?? "?"} of ${s.budget ?? "?"} evaluations, ${s.feasible ?? "?"} feasible${s.failed ? `, ${s.failed} failed` : ""}; `,
        result.converged ? "converged" : "not converged",
        ` (stop: ${String(result.stop_reason ?? "?").replaceAll("_", " ")}); ran on ${result.runner ?? "?"}.`,
        constraints.length ? ` Subject to ${constraints.map((c) => `${typeof c.min === "number" ? `${outputText(c.output, c.min)} ≤ ` : ""}${describeMetric(c.output, 0).label}${typeof c.max === "number" ? ` ≤ ${outputText(c.output, c.max)}` : ""} ${describeMetric(c.output, 0).unit}`).join(", ")}.` : "",
      ),
    ),
    plotPanel(`${describeMetric(result.objective.output, 0).label} against evaluation — ${name}`, historyFigure(result), "opt-history", { height: 460, testid: "opt-history", context }),
    bestPanel(result, baseSetup, job),
    el(
      "section",
      { class: "panel" },
      el("h3", {}, "Evaluations"),
      table(["#", ...paths.map(parameterTitle), ...outputs.map(outputTitle), "feasible", "status"], rows, { class: "grid compact", "data-testid": "opt-evaluations" }),
      (result.evaluations ?? []).length > MAX_ROWS ? el("p", { class: "muted" }, `The first ${MAX_ROWS} of ${result.evaluations.length}; the full result CSV has them all.`) : null,
    ),
  ]);
}
