// Study and optimisation figures (SPEC §9): a contour (carpet) of one output over two
// parameters with constraint boundaries, parallel coordinates and a scatter matrix for more,
// the sensitivities (tornado, regression, Sobol), and an optimisation's history.

import { escapeForPlotly } from "../dom.js";
import { describeMetric } from "../metrics.js";
import { parameterLabel, parameterToDisplay, parameterUnit } from "../study-names.js";
import { fmt, unitOfName } from "../units.js";

/** An output's display value (g, deg/g, %, …); null stays null. */
export const outputValue = (name, value) => (typeof value === "number" && Number.isFinite(value) ? describeMetric(name, value).value : null);

/** The CSV column of an output in its display unit: `max_trim_ay_g`, `lltd_front_percent`. */
export function displayColumn(name) {
  const { factor, unit } = describeMetric(name, 0);
  if (factor === 1) return name;
  const suffix = { g: "g", "%": "percent", "N/mm": "N_per_mm", "N/deg": "N_per_deg", mm: "mm", "km/h": "kph", kW: "kW" }[unit] ?? unit;
  return `${unitOfName(name).stem}_${suffix}`;
}

/** "Max trimmed ay [g]". */
export function outputTitle(name) {
  const { label, unit } = describeMetric(name, 0);
  return unit ? `${label} [${unit}]` : label;
}

/** "Front suspension: Anti-roll bar [N·m/deg]". */
export function parameterTitle(path) {
  const unit = parameterUnit(path);
  return unit ? `${parameterLabel(path)} [${unit}]` : parameterLabel(path);
}

/**
 * Whether outputs satisfy constraints (each `{output, min, max}` in SI; a missing bound is
 * open); null when an output a constraint needs is missing.
 */
export function satisfies(outputs, constraints) {
  for (const c of constraints) {
    const value = outputs?.[c.output];
    if (typeof value !== "number" || !Number.isFinite(value)) return null;
    if ((typeof c.min === "number" && value < c.min) || (typeof c.max === "number" && value > c.max)) return false;
  }
  return true;
}

/** The samples that ran (done or without some output), in order. */
export function ranSamples(result) {
  return (result.samples ?? []).filter((s) => s.status === "done" || s.status === "missing_output");
}

const CONSTRAINT_COLORS = ["#D55E00", "#CC79A7", "#E69F00", "#000000"];

/**
 * A contour of `output` over the first two parameters, the samples as markers (those violating
 * a constraint crossed), the base setup as a star and each constraint bound as an isoline of
 * its output.
 * @param {Object} result study result.
 * @param {string} output output name.
 * @param {{output: string, min?: number, max?: number}[]} constraints SI bounds.
 */
export function contourFigure(result, output, constraints = []) {
  const [px, py] = result.parameters.map((p) => p.path);
  const samples = ranSamples(result);
  const x = samples.map((s) => parameterToDisplay(px, s.values[px]));
  const y = samples.map((s) => parameterToDisplay(py, s.values[py]));
  // A grid fills the plane; a sampled design is interpolated between its samples.
  const connectgaps = result.design !== "grid";
  const title = outputTitle(output);
  const data = [
    {
      type: "contour",
      name: escapeForPlotly(describeMetric(output, 0).label),
      x,
      y,
      z: samples.map((s) => outputValue(output, s.outputs[output])),
      connectgaps,
      colorscale: "Viridis",
      contours: { showlabels: true, labelfont: { size: 10, color: "#fff" } },
      colorbar: { title: { text: escapeForPlotly(title), side: "right" } },
      hovertemplate: `${escapeForPlotly(parameterLabel(px))} %{x}<br>${escapeForPlotly(parameterLabel(py))} %{y}<br>${escapeForPlotly(describeMetric(output, 0).label)} %{z:.4g}<extra></extra>`,
    },
  ];
  constraints.forEach((c, k) => {
    const { label, unit } = describeMetric(c.output, 0);
    for (const [bound, which] of [
      [c.min, "min"],
      [c.max, "max"],
    ]) {
      if (typeof bound !== "number") continue;
      const level = outputValue(c.output, bound);
      data.push({
        type: "contour",
        name: escapeForPlotly(`${label} = ${fmt(level, 4)}${unit ? ` ${unit}` : ""} (${which})`),
        x,
        y,
        z: samples.map((s) => outputValue(c.output, s.outputs[c.output])),
        connectgaps,
        autocontour: false,
        contours: { start: level, end: level, size: 1, coloring: "none", showlabels: false },
        line: { color: CONSTRAINT_COLORS[k % CONSTRAINT_COLORS.length], width: 3, dash: which === "min" ? "dash" : "solid" },
        showscale: false,
        showlegend: true,
        hoverinfo: "skip",
      });
    }
  });
  const flags = samples.map((s) => satisfies(s.outputs, constraints));
  const custom = samples.map((s) => [outputValue(output, s.outputs[output]), s.status]);
  const pick = (keep) => {
    const index = samples.map((_, n) => n).filter((n) => keep(flags[n]));
    return { x: index.map((n) => x[n]), y: index.map((n) => y[n]), customdata: index.map((n) => custom[n]) };
  };
  const hover = `%{x}, %{y}: %{customdata[0]:.4g} (%{customdata[1]})<extra></extra>`;
  data.push({ type: "scatter", mode: "markers", name: constraints.length ? "samples within the constraints" : "samples", ...pick((f) => f !== false), hovertemplate: hover, marker: { color: "#fff", size: 7, line: { color: "#000", width: 1 } } });
  if (constraints.length) {
    data.push({ type: "scatter", mode: "markers", name: "samples violating a constraint", ...pick((f) => f === false), hovertemplate: hover, marker: { symbol: "x", color: "#D55E00", size: 9, line: { color: "#000", width: 0.5 } } });
  }
  const base = result.base?.values ?? {};
  if (typeof base[px] === "number" && typeof base[py] === "number") {
    data.push({
      type: "scatter",
      mode: "markers",
      name: "base setup",
      x: [parameterToDisplay(px, base[px])],
      y: [parameterToDisplay(py, base[py])],
      marker: { symbol: "star", size: 15, color: "#F0E442", line: { color: "#000", width: 1 } },
      hovertemplate: `base: %{x}, %{y}: ${fmt(outputValue(output, result.base.outputs?.[output]), 4)}<extra></extra>`,
    });
  }
  return {
    data,
    layout: {
      xaxis: { title: { text: escapeForPlotly(parameterTitle(px)) } },
      yaxis: { title: { text: escapeForPlotly(parameterTitle(py)) } },
      hovermode: "closest",
      legend: { orientation: "h", y: -0.18 },
    },
  };
}

/** One output against the only parameter. */
export function lineFigure(result, output) {
  const [p] = result.parameters.map((q) => q.path);
  const samples = ranSamples(result)
    .map((s) => [parameterToDisplay(p, s.values[p]), outputValue(output, s.outputs[output])])
    .sort((a, b) => a[0] - b[0]);
  return {
    data: [{ type: "scatter", mode: "lines+markers", name: escapeForPlotly(describeMetric(output, 0).label), x: samples.map(([v]) => v), y: samples.map(([, z]) => z) }],
    layout: { xaxis: { title: { text: escapeForPlotly(parameterTitle(p)) } }, yaxis: { title: { text: escapeForPlotly(outputTitle(output)) } }, hovermode: "closest" },
  };
}

/**
 * Parallel coordinates of every sample (parameters, then outputs), coloured by `output`; each
 * constraint's band is the constraint range of its axis.
 */
export function parallelFigure(result, output, constraints = []) {
  const samples = ranSamples(result).filter((s) => result.outputs.every((name) => typeof s.outputs[name] === "number"));
  const dimensions = [
    ...result.parameters.map((p) => ({ label: escapeForPlotly(parameterTitle(p.path)), values: samples.map((s) => parameterToDisplay(p.path, s.values[p.path])) })),
    ...result.outputs.map((name) => {
      const c = constraints.find((q) => q.output === name);
      const values = samples.map((s) => outputValue(name, s.outputs[name]));
      const dimension = { label: escapeForPlotly(outputTitle(name)), values };
      if (c) {
        const low = typeof c.min === "number" ? outputValue(name, c.min) : Math.min(...values);
        const high = typeof c.max === "number" ? outputValue(name, c.max) : Math.max(...values);
        dimension.constraintrange = [low, high];
      }
      return dimension;
    }),
  ];
  return {
    data: [
      {
        type: "parcoords",
        name: "samples",
        dimensions,
        line: { color: samples.map((s) => outputValue(output, s.outputs[output])), colorscale: "Viridis", showscale: true, colorbar: { title: { text: escapeForPlotly(outputTitle(output)) } } },
        labelangle: -15,
        labelside: "bottom",
      },
    ],
    layout: { margin: { l: 80, r: 90, t: 60, b: 80 } },
  };
}

/** A scatter matrix of the parameters and `output`, coloured by it; violators crossed. */
export function scatterMatrixFigure(result, output, constraints = []) {
  const samples = ranSamples(result);
  const flags = samples.map((s) => satisfies(s.outputs, constraints));
  const dimensions = [
    ...result.parameters.map((p) => ({ label: escapeForPlotly(parameterLabel(p.path).replace(/^.*: /, "")), values: samples.map((s) => parameterToDisplay(p.path, s.values[p.path])) })),
    { label: escapeForPlotly(describeMetric(output, 0).label), values: samples.map((s) => outputValue(output, s.outputs[output])) },
  ];
  return {
    data: [
      {
        type: "splom",
        name: "samples",
        dimensions,
        diagonal: { visible: false },
        showupperhalf: false,
        marker: {
          size: 6,
          color: samples.map((s) => outputValue(output, s.outputs[output])),
          colorscale: "Viridis",
          showscale: true,
          colorbar: { title: { text: escapeForPlotly(outputTitle(output)) } },
          symbol: flags.map((f) => (f === false ? "x" : "circle")),
          line: { color: "#333", width: 0.5 },
        },
      },
    ],
    layout: { hovermode: "closest", dragmode: "select" },
  };
}

/**
 * The sensitivities of one output as horizontal bars, largest on top.
 * @param {"tornado"|"regression"|"sobol"} method
 */
export function sensitivityFigure(result, output, method) {
  const entry = result.sensitivity?.[output] ?? {};
  const { label, unit } = describeMetric(output, 0);
  const layout = { yaxis: { autorange: "reversed", automargin: true }, hovermode: "closest", legend: { orientation: "h", x: 0, y: 1.02, yanchor: "bottom" }, margin: { l: 260, r: 20, t: 50, b: 60 } };
  if (method === "tornado") {
    const bars = entry.tornado ?? [];
    const base = outputValue(output, result.base?.outputs?.[output]);
    const names = bars.map((b) => escapeForPlotly(parameterLabel(b.path)));
    const end = (key, valueKey, name, color) => ({
      type: "bar",
      orientation: "h",
      name,
      y: names,
      x: bars.map((b) => (typeof b[key] === "number" && base !== null ? outputValue(output, b[key]) - base : null)),
      base: base ?? 0,
      customdata: bars.map((b) => [parameterToDisplay(b.path, b[valueKey]), parameterUnit(b.path), outputValue(output, b[key])]),
      meta: { columns: ["parameter_value", "parameter_unit", "output_value"] },
      hovertemplate: `%{y} at %{customdata[0]} %{customdata[1]}: %{customdata[2]:.4g} ${escapeForPlotly(unit)}<extra>${name}</extra>`,
      marker: { color },
    });
    return {
      data: [end("low", "low_value", "parameter at its low end", "#56B4E9"), end("high", "high_value", "parameter at its high end", "#D55E00")],
      layout: {
        ...layout,
        barmode: "overlay",
        xaxis: { title: { text: escapeForPlotly(`${label}${unit ? ` [${unit}]` : ""}, the others at their base values (base ${fmt(base, 4)})`) } },
        shapes: base === null ? [] : [{ type: "line", x0: base, x1: base, yref: "paper", y0: 0, y1: 1, line: { color: "#000", width: 1.5 } }],
        meta: { csv: { x: "output_minus_base", y: "parameter" } },
      },
    };
  }
  if (method === "sobol") {
    const sobol = entry.sobol ?? {};
    const paths = Object.keys(sobol.S1 ?? {});
    const names = paths.map((p) => escapeForPlotly(parameterLabel(p)));
    return {
      data: [
        { type: "bar", orientation: "h", name: "first order S1", y: names, x: paths.map((p) => sobol.S1[p]), error_x: { type: "data", array: paths.map((p) => sobol.S1_conf?.[p] ?? 0), visible: true }, marker: { color: "#0072B2" } },
        { type: "bar", orientation: "h", name: "total ST", y: names, x: paths.map((p) => sobol.ST?.[p]), marker: { color: "#E69F00" } },
      ],
      layout: { ...layout, barmode: "group", xaxis: { title: { text: `Sobol index [-] (${sobol.samples ?? "?"} samples, ${sobol.estimator ?? "?"})` }, range: [0, 1.05] }, meta: { csv: { x: "sobol_index", y: "parameter" } } },
    };
  }
  const regression = entry.regression ?? {};
  const paths = regression.rank ?? Object.keys(regression.src ?? {});
  return {
    data: [
      {
        type: "bar",
        orientation: "h",
        name: "standardised regression coefficient",
        y: paths.map((p) => escapeForPlotly(parameterLabel(p))),
        x: paths.map((p) => regression.src?.[p]),
        marker: { color: paths.map((p) => ((regression.src?.[p] ?? 0) >= 0 ? "#009E73" : "#D55E00")) },
        hovertemplate: "%{y}: SRC %{x:.3f}<extra></extra>",
      },
    ],
    layout: { ...layout, xaxis: { title: { text: `standardised regression coefficient SRC [-] (R² ${fmt(regression.r2, 3)}, ${regression.samples ?? "?"} samples)` }, range: [-1.05, 1.05], zeroline: true }, meta: { csv: { x: "src", y: "parameter" } } },
  };
}

/** Evaluations of an optimisation that have the objective, in order. */
function objectivePoints(result) {
  const name = result.objective.output;
  return (result.evaluations ?? []).map((e) => ({ e, value: outputValue(name, e.outputs?.[name]) }));
}

/**
 * The objective against evaluation: feasible and infeasible points, the best feasible so far
 * as a step line, the best as a star.
 */
export function historyFigure(result) {
  const name = result.objective.output;
  const maximise = result.objective.sense !== "min";
  const points = objectivePoints(result);
  const paths = result.parameters.map((p) => p.path);
  const columns = [...paths, "violation", "status"];
  const custom = (e) => [...paths.map((p) => parameterToDisplay(p, e.values?.[p])), e.violation ?? null, e.status];
  const hoverValues = paths.map((p, k) => `${escapeForPlotly(parameterLabel(p).replace(/^.*: /, ""))} %{customdata[${k}]:.5g}`).join("<br>");
  const trace = (keep, name2, marker) => {
    const chosen = points.filter(({ e, value }) => value !== null && keep(e));
    return {
      type: "scatter",
      mode: "markers",
      name: name2,
      x: chosen.map(({ e }) => e.index),
      y: chosen.map(({ value }) => value),
      customdata: chosen.map(({ e }) => custom(e)),
      meta: { columns },
      hovertemplate: `evaluation %{x}: %{y:.5g}<br>${hoverValues}<br>violation %{customdata[${paths.length}]:.3g}<extra>${name2}</extra>`,
      marker,
    };
  };
  let best = null;
  const bestX = [];
  const bestY = [];
  for (const { e, value } of points) {
    if (e.feasible && value !== null && (best === null || (maximise ? value > best : value < best))) best = value;
    if (best !== null) {
      bestX.push(e.index);
      bestY.push(best);
    }
  }
  const missing = points.filter(({ value }) => value === null).length;
  const data = [
    trace((e) => e.feasible, "feasible", { color: "#0072B2", size: 8 }),
    trace((e) => !e.feasible, `infeasible (a constraint violated)${missing ? `; ${missing} without an output not drawn` : ""}`, { color: "#D55E00", symbol: "x", size: 9 }),
    { type: "scatter", mode: "lines", name: `best feasible so far (${maximise ? "max" : "min"})`, x: bestX, y: bestY, line: { shape: "hv", color: "#009E73", width: 2 }, hovertemplate: "after evaluation %{x}: best %{y:.5g}<extra></extra>" },
  ];
  const chosen = result.best;
  const bestValue = chosen ? outputValue(name, chosen.outputs?.[name]) : null;
  if (chosen && bestValue !== null) {
    data.push({
      type: "scatter",
      mode: "markers",
      name: `best: evaluation ${chosen.index}${chosen.feasible ? "" : " (infeasible: nearest to feasible)"}`,
      x: [chosen.index],
      y: [bestValue],
      marker: { symbol: "star", size: 18, color: "#F0E442", line: { color: "#000", width: 1 } },
      hovertemplate: "best: evaluation %{x}, %{y:.5g}<extra></extra>",
      meta: { csv: false },
    });
  }
  return {
    data,
    layout: {
      xaxis: { title: { text: "evaluation" }, rangemode: "tozero" },
      yaxis: { title: { text: escapeForPlotly(outputTitle(name)) } },
      hovermode: "closest",
      legend: { orientation: "h", y: -0.2 },
      meta: { csv: { x: "evaluation", y: displayColumn(name) } },
    },
  };
}
