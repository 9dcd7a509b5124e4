// The parameter forms of the job kinds in the run panel (SI parameters of SPEC §7–§9; display
// units on screen). Studies and optimisations are in run-studies.js, the lap in run-lap.js.

import { el } from "../dom.js";
import { FIELD_GROUPS } from "../setup-fields.js";
import { STANDARD_GRAVITY_MPS2, fromDisplay } from "../units.js";
import { lapForm } from "./run-lap.js";

export function numberField(id, label, value, unit, attrs = {}) {
  const input = el("input", { type: "number", step: "any", id, value: String(value), ...attrs });
  return {
    input,
    row: el("div", { class: "field" }, el("label", { for: id }, label), el("div", { class: "control" }, input, unit ? el("span", { class: "unit" }, unit) : null)),
  };
}

export function rangeFields(prefix, label, start, stop, count) {
  const s = numberField(`${prefix}-start`, `${label} from`, start, "deg");
  const e = numberField(`${prefix}-stop`, "to", stop, "deg");
  const c = numberField(`${prefix}-count`, "points", count, "", { step: "1", min: "1" });
  return {
    rows: el("div", { class: "range" }, s.row, e.row, c.row),
    value: () => ({ start: s.input.valueAsNumber, stop: e.input.valueAsNumber, count: c.input.valueAsNumber }),
  };
}

/**
 * The parameter form of each job kind: `node` to show and `params()`, which returns the SI job
 * parameters (or a promise of them) and throws an Error naming the field on bad input.
 */
export function kindForm(kind, setup) {
  if (kind === "lap") return lapForm();
  if (kind === "solve") return solveForm();
  if (kind === "ymd") {
    const speed = numberField("ymd-speed", "Speed", 100, "km/h");
    const beta = rangeFields("ymd-beta", "β", -8, 8, 17);
    const steer = rangeFields("ymd-steer", "Steer δ", -8, 8, 17);
    // With a front steer table over rack travel the grid may run over the rack instead.
    const rackTravel = setup?.suspension?.front?.tables?.steer?.rack_travel_mm;
    const rackSpan = Array.isArray(rackTravel) && rackTravel.length ? Math.min(...rackTravel.map(Math.abs).filter((v) => v > 0)) : null;
    const rack = rackSpan ? rangeFields("ymd-rack", "Rack travel", -rackSpan, rackSpan, 9) : null;
    rack?.rows.querySelectorAll(".unit").forEach((u) => {
      if (u.textContent === "deg") u.textContent = "mm";
    });
    const axis = rack
      ? el("select", { id: "ymd-steer-axis" }, el("option", { value: "steer" }, "mean road-wheel angle δ"), el("option", { value: "rack" }, "rack travel"))
      : null;
    if (rack) {
      rack.rows.hidden = true;
      axis.addEventListener("change", () => {
        rack.rows.hidden = axis.value !== "rack";
        steer.rows.hidden = axis.value === "rack";
      });
    }
    const mode = el(
      "select",
      { id: "ymd-long-mode" },
      el("option", { value: "accel" }, "tangential acceleration"),
      el("option", { value: "throttle" }, "fixed throttle/brake u"),
    );
    const longitudinal = numberField("ymd-long", "value", 0, "");
    const unit = longitudinal.row.querySelector(".unit") ?? el("span", { class: "unit" });
    longitudinal.row.querySelector(".control").append(unit);
    const syncUnit = () => {
      unit.textContent = mode.value === "accel" ? "g" : "(−1..1)";
    };
    mode.addEventListener("change", syncUnit);
    syncUnit();
    return {
      node: el(
        "div",
        {},
        speed.row,
        beta.rows,
        axis ? el("div", { class: "field" }, el("label", { for: axis.id }, "Steer axis"), el("div", { class: "control" }, axis)) : null,
        steer.rows,
        rack?.rows,
        el("div", { class: "field" }, el("label", { for: mode.id }, "Longitudinal"), el("div", { class: "control" }, mode)),
        longitudinal.row,
      ),
      params: () => {
        const params = { speed_kph: speed.input.valueAsNumber, beta_deg: beta.value() };
        if (axis?.value === "rack") params.rack_mm = rack.value();
        else params.steer_deg = steer.value();
        if (mode.value === "accel") params.tangential_accel_mps2 = longitudinal.input.valueAsNumber * STANDARD_GRAVITY_MPS2;
        else params.throttle = longitudinal.input.valueAsNumber;
        return params;
      },
    };
  }
  if (kind === "gg") {
    const speeds = el("input", { type: "text", id: "gg-speeds", value: "60, 100, 160" });
    const levels = numberField("gg-levels", "ax levels", 9, "", { step: "1", min: "2" });
    return {
      node: el(
        "div",
        {},
        el("div", { class: "field" }, el("label", { for: speeds.id }, "Speeds (comma separated)"), el("div", { class: "control" }, speeds, el("span", { class: "unit" }, "km/h"))),
        levels.row,
      ),
      params: () => ({
        speed_kph: speeds.value.split(",").map((s) => s.trim()).filter((s) => s !== "").map(Number),
        ax_levels: levels.input.valueAsNumber,
      }),
    };
  }
  if (kind === "sweep") {
    // One numeric setup field over a list of values; each value is a full YMD.
    const numeric = FIELD_GROUPS.flatMap((group) =>
      group.fields.filter((f) => f.unit !== undefined && !f.nullable).map((f) => ({ ...f, group: group.title })),
    );
    const parameter = el(
      "select",
      { id: "sweep-parameter" },
      numeric.map((f) =>
        el("option", { value: f.path, selected: f.path === "suspension.front.arb_roll_stiffness_Nm_per_deg" }, `${f.group}: ${f.label}${f.unit ? ` [${f.unit}]` : ""}`),
      ),
    );
    const values = el("input", { type: "text", id: "sweep-values", value: "500, 900, 1300" });
    const unit = el("span", { class: "unit" });
    const syncUnit = () => {
      unit.textContent = numeric.find((f) => f.path === parameter.value)?.unit ?? "";
    };
    parameter.addEventListener("change", syncUnit);
    syncUnit();
    const ymd = kindForm("ymd", setup);
    return {
      node: el(
        "div",
        {},
        el("div", { class: "field" }, el("label", { for: parameter.id }, "Parameter"), el("div", { class: "control" }, parameter)),
        el("div", { class: "field" }, el("label", { for: values.id }, "Values (comma separated)"), el("div", { class: "control" }, values, unit)),
        el("p", { class: "muted" }, "Each value runs this YMD:"),
        ymd.node,
      ),
      params: () => {
        const displayUnit = numeric.find((f) => f.path === parameter.value)?.unit ?? "";
        return {
          ...ymd.params(),
          parameter: parameter.value,
          values: values.value.split(",").map((v) => v.trim()).filter((v) => v !== "").map((v) => fromDisplay(Number(v), displayUnit)),
        };
      },
    };
  }
  if (kind === "handling") {
    const radii = el("input", { type: "text", id: "handling-radii", value: "40, 100" });
    return {
      node: el(
        "div",
        {},
        el("div", { class: "field" }, el("label", { for: radii.id }, "Circle radii (comma separated)"), el("div", { class: "control" }, radii, el("span", { class: "unit" }, "m"))),
      ),
      params: () => ({ radius_m: radii.value.split(",").map((s) => s.trim()).filter((s) => s !== "").map(Number) }),
    };
  }
  const speed = numberField("wt-speed", "Speed", 100, "km/h");
  const ay = numberField("wt-ay", "Lateral acceleration ay", 1.0, "g");
  const ax = numberField("wt-ax", "Longitudinal acceleration ax", 0, "g");
  return {
    node: el("div", {}, speed.row, ay.row, ax.row),
    params: () => ({
      speed_kph: speed.input.valueAsNumber,
      ay_mps2: ay.input.valueAsNumber * STANDARD_GRAVITY_MPS2,
      ax_mps2: ax.input.valueAsNumber * STANDARD_GRAVITY_MPS2,
    }),
  };
}


/** One operating point (`solve`): speed, body slip, steer and the longitudinal condition. */
function solveForm() {
  const speed = numberField("solve-speed", "Speed", 100, "km/h");
  const beta = numberField("solve-beta", "Body slip β", -2, "deg");
  const steer = numberField("solve-steer", "Steer δ", 2, "deg");
  const ax = numberField("solve-ax", "Tangential acceleration", 0, "g");
  return {
    node: el("div", {}, speed.row, beta.row, steer.row, ax.row),
    params: () => ({
      speed_kph: speed.input.valueAsNumber,
      beta_deg: beta.input.valueAsNumber,
      steer_deg: steer.input.valueAsNumber,
      tangential_accel_mps2: ax.input.valueAsNumber * STANDARD_GRAVITY_MPS2,
    }),
  };
}
