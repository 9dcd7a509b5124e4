// The run-panel forms of studies and optimisations (SPEC §9): parameters (dotted setup paths,
// or `params.<name>` of the analysis) with a range or discrete values in their display units,
// the design or the method, the analysis each sample runs (another kind's form) and the
// outputs, objective and constraints by name. The service checks every value up front and
// names the parameter and the bound of one it refuses.

import { el } from "../dom.js";
import { field, readNumber, textInput } from "../form-controls.js";
import { describeMetric } from "../metrics.js";
import { getPath } from "../setup-fields.js";
import {
  ANALYSIS_KINDS,
  ANALYSIS_PARAMETERS,
  SETUP_PARAMETERS,
  outputSuggestions,
  parameterFromDisplay,
  parameterToDisplay,
  parameterUnit,
} from "../study-names.js";
import { fmt, parseList } from "../units.js";
import { kindForm } from "./run-forms.js";

const DEFAULT_OUTPUTS = {
  ymd: ["max_trim_ay_mps2", "understeer_gradient_deg_per_g"],
  solve: ["ay_mps2", "yaw_moment_Nm"],
  gg: [],
  lap: ["lap_time_s"],
};

let rowCount = 0;

/**
 * One parameter row: path, range (min, max and a grid's count) or discrete values, in the
 * field's display unit, with the setup's base value beside it.
 */
function parameterRow(setup, defaults, { grid, remove }) {
  const n = (rowCount += 1);
  const id = (name) => `sp-${n}-${name}`;
  const path = el(
    "select",
    { id: id("path"), "aria-label": `parameter ${n} path` },
    el("optgroup", { label: "Setup" }, SETUP_PARAMETERS.map((p) => el("option", { value: p.path, selected: p.path === defaults.path }, `${p.label}${p.unit ? ` [${p.unit}]` : ""}`))),
    el("optgroup", { label: "Analysis" }, ANALYSIS_PARAMETERS.map((p) => el("option", { value: p.path, selected: p.path === defaults.path }, `${p.label} [${p.unit}]`))),
  );
  const form = el("select", { id: id("form"), "aria-label": `parameter ${n} form` }, el("option", { value: "range" }, "range"), el("option", { value: "values", selected: Boolean(defaults.values) }, "values"));
  const min = textInput(id("min"), defaults.min ?? "", 8, { "aria-label": `parameter ${n} min` });
  const max = textInput(id("max"), defaults.max ?? "", 8, { "aria-label": `parameter ${n} max` });
  const count = textInput(id("count"), defaults.count ?? 3, 4, { "aria-label": `parameter ${n} count` });
  const values = el("input", { type: "text", id: id("values"), value: (defaults.values ?? []).join(", "), size: 22, "aria-label": `parameter ${n} values` });
  const unit = el("span", { class: "unit" });
  const base = el("span", { class: "muted" });
  const rangeBox = el("span", { class: "inline" }, min, " to ", max, el("span", { class: "grid-count" }, " count ", count));
  const removeButton = el("button", { type: "button", "aria-label": `remove parameter ${n}`, onclick: () => remove(row) }, "Remove");
  const row = el("div", { class: "study-parameter toolbar", "data-testid": "study-parameter" }, path, form, rangeBox, values, unit, base, removeButton);
  const sync = () => {
    const p = path.value;
    unit.textContent = parameterUnit(p);
    const value = p.startsWith("params.") ? null : getPath(setup ?? {}, p);
    base.textContent = typeof value === "number" ? `base ${fmt(parameterToDisplay(p, value), 6)}` : "";
    rangeBox.hidden = form.value !== "range";
    values.hidden = form.value !== "values";
    count.parentElement.hidden = !grid();
  };
  path.addEventListener("change", sync);
  form.addEventListener("change", sync);
  row.sync = sync;
  row.spec = () => {
    const p = path.value;
    const label = `Parameter ${p}`;
    if (form.value === "values") {
      const list = parseList(values.value);
      if (list.error) throw new Error(`${label} values: ${list.error}`);
      if (!list.values.length) throw new Error(`${label} values: give at least one value`);
      return { path: p, values: list.values.map((v) => parameterFromDisplay(p, v)) };
    }
    const spec = { path: p, min: parameterFromDisplay(p, readNumber(min, `${label} min`)), max: parameterFromDisplay(p, readNumber(max, `${label} max`)) };
    if (grid()) spec.count = readNumber(count, `${label} count`, { integer: true });
    return spec;
  };
  sync();
  return row;
}

/** The analysis a study or optimisation runs: a kind and that kind's own form. */
function analysisBlock(setup, onChange) {
  const kind = el("select", { id: "study-analysis" }, ANALYSIS_KINDS.map(([value, label]) => el("option", { value }, label)));
  const holder = el("div", { class: "analysis-params" });
  let form = kindForm("ymd", setup);
  holder.append(form.node);
  // The parameters as far as they can be read now (a g-g's speeds name its outputs).
  const current = () => {
    try {
      const params = form.params();
      return params instanceof Promise ? {} : params;
    } catch {
      return {};
    }
  };
  kind.addEventListener("change", () => {
    form = kindForm(kind.value, setup);
    holder.replaceChildren(form.node);
    onChange(kind.value, current());
  });
  holder.addEventListener("change", () => onChange(kind.value, current()));
  return {
    node: el("fieldset", { class: "analysis" }, el("legend", {}, "Analysis of each sample"), field(kind.id, "Analysis", kind), holder),
    kind: () => kind.value,
    spec: async () => ({ kind: kind.value, params: await form.params() }),
  };
}

/** A datalist of the analysis' output names, for the output inputs. */
function outputList(id) {
  const list = el("datalist", { id });
  return {
    node: list,
    fill: (names) => list.replaceChildren(...names.map((name) => el("option", { value: name }, describeMetric(name, 0).label))),
  };
}

/** The study's outputs: boxes for the analysis' usual outputs, and any other by name. */
function outputsBlock(analysis) {
  const boxes = el("div", { class: "toolbar outputs", "data-testid": "study-outputs" });
  const other = el("input", { type: "text", id: "study-outputs-other", size: 40, placeholder: "other outputs, by name, comma separated" });
  let shownKind = null;
  const fill = (kind, params = {}) => {
    // Ticks survive a change of the analysis' parameters, not of its kind.
    const ticked = kind === shownKind ? new Set([...boxes.querySelectorAll("input:checked")].map((box) => box.value)) : null;
    shownKind = kind;
    const defaults = ticked ? [...ticked] : (DEFAULT_OUTPUTS[kind] ?? []);
    const names = outputSuggestions(kind, params);
    boxes.replaceChildren(
      ...names.map((name) =>
        el(
          "label",
          { class: "inline" },
          el("input", { type: "checkbox", value: name, id: `so-${name}`, checked: defaults.includes(name) || (!defaults.length && name === names[0]) }),
          describeMetric(name, 0).label,
        ),
      ),
    );
  };
  fill(analysis.kind());
  return {
    node: el("div", {}, el("p", { class: "muted" }, "Outputs kept for each sample:"), boxes, field(other.id, "Other outputs", other)),
    fill,
    names: () => {
      const names = [...boxes.querySelectorAll("input:checked")].map((box) => box.value);
      for (const name of other.value.split(/[,\s]+/).map((s) => s.trim()).filter(Boolean)) if (!names.includes(name)) names.push(name);
      if (!names.length) throw new Error("Outputs: tick at least one output");
      return names;
    },
  };
}

let constraintCount = 0;

/** One constraint row: an output by name, a lower and an upper bound in its display unit. */
function constraintRow(listId, defaults, remove) {
  const n = (constraintCount += 1);
  const output = el("input", { type: "text", id: `oc-${n}-output`, list: listId, value: defaults.output ?? "", size: 30, "aria-label": `constraint ${n} output` });
  const min = textInput(`oc-${n}-min`, defaults.min ?? "", 7, { "aria-label": `constraint ${n} min` });
  const max = textInput(`oc-${n}-max`, defaults.max ?? "", 7, { "aria-label": `constraint ${n} max` });
  const unit = el("span", { class: "unit" });
  const sync = () => {
    unit.textContent = output.value ? describeMetric(output.value.trim(), 0).unit : "";
  };
  output.addEventListener("input", sync);
  const row = el(
    "div",
    { class: "toolbar opt-constraint", "data-testid": "opt-constraint" },
    output,
    " between ",
    min,
    " and ",
    max,
    unit,
    el("button", { type: "button", "aria-label": `remove constraint ${n}`, onclick: () => remove(row) }, "Remove"),
  );
  row.spec = () => {
    const name = output.value.trim();
    if (!name) throw new Error(`Constraint ${n}: name an output`);
    const { factor } = describeMetric(name, 0);
    const low = readNumber(min, `Constraint ${name} min`, { optional: true });
    const high = readNumber(max, `Constraint ${name} max`, { optional: true });
    if (low === null && high === null) throw new Error(`Constraint ${name}: give a lower or an upper bound`);
    const spec = { output: name };
    if (low !== null) spec.min = low / factor;
    if (high !== null) spec.max = high / factor;
    return spec;
  };
  sync();
  return row;
}

const STUDY_DEFAULTS = [
  { path: "suspension.front.arb_roll_stiffness_Nm_per_deg", min: 500, max: 1300, count: 3 },
  { path: "aero.balance_front", min: 0.38, max: 0.46, count: 3 },
];
const OPTIMISE_DEFAULTS = [
  { path: "aero.balance_front", min: 0.35, max: 0.55 },
  { path: "suspension.front.arb_roll_stiffness_Nm_per_deg", values: [500, 900, 1300] },
];

/**
 * The form of a study or an optimisation.
 * @param {"study"|"optimise"} kind
 * @param {Object|null} setup the revision's body (base values beside the parameters).
 */
export function studyForm(kind, setup) {
  const optimise = kind === "optimise";
  const design = el("select", { id: "study-design" }, ["grid", "lhs", "sobol"].map((d) => el("option", { value: d }, { grid: "grid (full factorial)", lhs: "Latin hypercube (lhs)", sobol: "Sobol' sequence" }[d])));
  const samples = textInput("study-samples", 64, 6);
  const seed = textInput(optimise ? "opt-seed" : "study-seed", optimise ? 1 : 0, 6);
  const tornado = el("input", { type: "checkbox", id: "study-tornado", checked: true });
  const grid = () => !optimise && design.value === "grid";
  const rows = el("div", { "data-testid": "study-parameters" });
  const removeRow = (row) => {
    if (rows.children.length > 1) row.remove();
  };
  const addRow = (defaults) => rows.append(parameterRow(setup, defaults, { grid, remove: removeRow }));
  for (const defaults of optimise ? OPTIMISE_DEFAULTS : STUDY_DEFAULTS) addRow(defaults);
  const addButton = el("button", { type: "button", id: "study-add-parameter", onclick: () => addRow({ path: "aero.downforce_area_m2", min: 2, max: 2.4, count: 3 }) }, "Add parameter");
  const samplesRow = field(samples.id, "Samples", samples, "");
  const syncDesign = () => {
    samplesRow.hidden = grid() || optimise;
    for (const row of rows.children) row.sync?.();
  };
  design.addEventListener("change", syncDesign);

  const datalist = outputList(optimise ? "opt-outputs" : "study-output-names");
  let outputs = null;
  const analysis = analysisBlock(setup, (analysisKind, params) => {
    datalist.fill(outputSuggestions(analysisKind, params));
    outputs?.fill(analysisKind, params);
  });
  datalist.fill(outputSuggestions("ymd"));

  if (!optimise) {
    outputs = outputsBlock(analysis);
    syncDesign();
    return {
      node: el(
        "div",
        { "data-testid": "study-form" },
        el("p", { class: "muted" }, "Parameters: a range (min, max and, for a grid, the count of values) or discrete values, in the field's unit."),
        rows,
        el("div", { class: "toolbar" }, addButton),
        field(design.id, "Design", design),
        samplesRow,
        field(seed.id, "Seed (sampled designs)", seed),
        field(tornado.id, "One-at-a-time (tornado) runs", tornado),
        analysis.node,
        outputs.node,
        datalist.node,
      ),
      params: async () => {
        const spec = {
          parameters: [...rows.children].map((row) => row.spec()),
          design: design.value,
          seed: readNumber(seed, "Seed", { integer: true }),
          tornado: tornado.checked,
          analysis: await analysis.spec(),
          outputs: outputs.names(),
        };
        if (design.value !== "grid") spec.samples = readNumber(samples, "Samples", { integer: true });
        return spec;
      },
    };
  }

  const objective = el("input", { type: "text", id: "opt-objective", list: datalist.node.id, value: "max_trim_ay_mps2", size: 30 });
  const sense = el("select", { id: "opt-sense" }, el("option", { value: "max" }, "maximise"), el("option", { value: "min" }, "minimise"));
  const constraints = el("div", { "data-testid": "opt-constraints" });
  const removeConstraint = (row) => row.remove();
  const addConstraint = (defaults) => constraints.append(constraintRow(datalist.node.id, defaults, removeConstraint));
  addConstraint({ output: "understeer_gradient_deg_per_g", min: 0.5, max: 1.5 });
  const budget = textInput("opt-budget", 40, 6);
  const method = el(
    "select",
    { id: "opt-method" },
    [
      ["auto", "auto (COBYQA for continuous parameters, else TPE)"],
      ["cobyqa", "COBYQA (continuous, trust region)"],
      ["tpe", "TPE (optuna; discrete and continuous)"],
      ["differential_evolution", "differential evolution (scipy)"],
    ].map(([value, label]) => el("option", { value }, label)),
  );
  syncDesign();
  return {
    node: el(
      "div",
      { "data-testid": "optimise-form" },
      el("p", { class: "muted" }, "Parameters: continuous (min to max) or discrete values (bar blades, a spring catalogue), in the field's unit."),
      rows,
      el("div", { class: "toolbar" }, addButton),
      analysis.node,
      el("div", { class: "field" }, el("label", { for: objective.id }, "Objective"), el("div", { class: "control" }, sense, objective)),
      el("p", { class: "muted" }, "Constraints: bounds on other outputs, in their display units (deg/g, g, …)."),
      constraints,
      el("div", { class: "toolbar" }, el("button", { type: "button", id: "opt-add-constraint", onclick: () => addConstraint({}) }, "Add constraint")),
      field(budget.id, "Budget (most evaluations)", budget),
      field(seed.id, "Seed", seed),
      field(method.id, "Method", method),
      datalist.node,
    ),
    params: async () => {
      const name = objective.value.trim();
      if (!name) throw new Error("Objective: name an output");
      return {
        parameters: [...rows.children].map((row) => row.spec()),
        analysis: await analysis.spec(),
        objective: { output: name, sense: sense.value },
        constraints: [...constraints.children].map((row) => row.spec()),
        budget: readNumber(budget, "Budget", { integer: true }),
        seed: readNumber(seed, "Seed", { integer: true }),
        method: method.value,
      };
    },
  };
}
