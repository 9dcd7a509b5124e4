// Run panel: start YMD, g-g-V and weight-transfer jobs; live progress; cancel. Job tables.

import { ApiError, api } from "../api.js";
import { clear, el, formatTime, setStatus, table } from "../dom.js";
import { FIELD_GROUPS } from "../setup-fields.js";
import { STANDARD_GRAVITY_MPS2, fmt, fromDisplay } from "../units.js";

const TERMINAL = new Set(["done", "failed", "cancelled"]);

function numberField(id, label, value, unit, attrs = {}) {
  const input = el("input", { type: "number", step: "any", id, value: String(value), ...attrs });
  return {
    input,
    row: el("div", { class: "field" }, el("label", { for: id }, label), el("div", { class: "control" }, input, unit ? el("span", { class: "unit" }, unit) : null)),
  };
}

function rangeFields(prefix, label, start, stop, count) {
  const s = numberField(`${prefix}-start`, `${label} from`, start, "deg");
  const e = numberField(`${prefix}-stop`, "to", stop, "deg");
  const c = numberField(`${prefix}-count`, "points", count, "", { step: "1", min: "1" });
  return {
    rows: el("div", { class: "range" }, s.row, e.row, c.row),
    value: () => ({ start: s.input.valueAsNumber, stop: e.input.valueAsNumber, count: c.input.valueAsNumber }),
  };
}

/** The parameter form of each job kind; `params()` returns the SI job parameters. */
function kindForm(kind, setup) {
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

/**
 * Follow a job until it ends, calling `onUpdate(job)` on each change.
 * Uses the server-sent event stream when the service offers it, else polls.
 * @returns {{stop: () => void}}
 */
export function followJob(jobId, onUpdate) {
  let stopped = false;
  let timer = null;
  let source = null;
  const poll = async () => {
    if (stopped) return;
    try {
      const job = await api.get(`/api/jobs/${jobId}`);
      onUpdate(job);
      if (TERMINAL.has(job.status)) return;
    } catch (error) {
      onUpdate({ id: jobId, status: "failed", progress: 0, error: String(error.message ?? error) });
      return;
    }
    timer = setTimeout(poll, 400);
  };
  if (typeof EventSource === "function" && !localStorage.getItem("cornerlab.token")) {
    // The stream sends `progress` on each change and one `end`; a dropped stream falls back
    // to polling. (EventSource cannot send a bearer token, so authenticated sessions poll.)
    source = new EventSource(`/api/jobs/${jobId}/events`);
    const handle = (event) => {
      const state = JSON.parse(event.data);
      onUpdate(state);
      if (event.type === "end" || TERMINAL.has(state.status)) {
        source.close();
        stopped = true;
      }
    };
    source.addEventListener("progress", handle);
    source.addEventListener("end", handle);
    source.onerror = () => {
      source.close();
      if (!stopped) poll();
    };
  } else poll();
  return {
    stop: () => {
      stopped = true;
      source?.close();
      clearTimeout(timer);
    },
  };
}

function progressView(job) {
  const percent = Math.round(100 * (job.progress ?? 0));
  return el(
    "div",
    { class: "job-progress", "data-status": job.status },
    el("progress", { max: "100", value: String(percent), "aria-label": `job ${job.id} progress` }),
    el("span", { class: "status", "data-testid": "job-status" }, `${job.status} ${percent} %`),
    job.error ? el("span", { class: "error" }, job.error) : null,
  );
}

/** The run panel of a setup (latest revision). */
export function runPanel(detail, onFinished) {
  const kinds = [
    ["ymd", "Yaw moment diagram"],
    ["gg", "g-g-V envelopes"],
    ["wt", "Weight transfer"],
    ["handling", "Handling summary (single track)"],
    ["sweep", "Parameter sweep (YMD metrics)"],
  ];
  const kindSelect = el("select", { id: "run-kind" }, kinds.map(([value, label]) => el("option", { value }, label)));
  const paramsHolder = el("div", { class: "params" });
  const setup = detail.latest?.setup ?? null;
  let form = kindForm("ymd", setup);
  paramsHolder.append(form.node);
  kindSelect.addEventListener("change", () => {
    form = kindForm(kindSelect.value, setup);
    clear(paramsHolder).append(form.node);
  });
  const errors = el("p", { class: "field-error", role: "alert", hidden: true, id: "run-errors" });
  const live = el("div", { class: "live", "aria-live": "polite", "data-testid": "run-live" });
  const start = el("button", { type: "submit", class: "primary", id: "run-start" }, "Start");
  const panel = el(
    "form",
    { class: "panel run-panel", "data-testid": "run-panel", novalidate: true },
    el("h3", {}, `Run on r${detail.revision}`),
    el("div", { class: "field" }, el("label", { for: kindSelect.id }, "Computation"), el("div", { class: "control" }, kindSelect)),
    paramsHolder,
    errors,
    el("div", { class: "toolbar" }, start),
    live,
  );
  panel.addEventListener("submit", async (event) => {
    event.preventDefault();
    errors.hidden = true;
    let job;
    try {
      job = await api.post("/api/jobs", { setup_id: detail.id, revision: detail.revision, kind: kindSelect.value, params: form.params() });
    } catch (error) {
      errors.textContent = error instanceof ApiError ? error.message : String(error);
      errors.hidden = false;
      return;
    }
    const row = el("div", { class: "job-row", "data-job-id": job.id });
    const cancel = el(
      "button",
      {
        type: "button",
        onclick: async () => {
          await api.post(`/api/jobs/${job.id}/cancel`);
          setStatus(`Cancel requested for job ${job.id}`);
        },
      },
      "Cancel",
    );
    const statusHolder = el("div", {}, progressView(job));
    row.append(el("strong", {}, `Job ${job.id} (${kindSelect.value})`), statusHolder, cancel);
    live.prepend(row);
    followJob(job.id, (update) => {
      clear(statusHolder).append(progressView(update));
      if (TERMINAL.has(update.status)) {
        cancel.remove();
        if (update.status === "done") {
          row.append(el("a", { href: `#/results/${job.id}`, class: "button primary", "data-testid": "open-result" }, "Open result"));
          setStatus(`Job ${job.id} done`);
        }
        onFinished?.(update);
      }
    });
  });
  return panel;
}

function paramSummary(job) {
  const p = job.params ?? {};
  const parts = [];
  if (p.speed_kph !== undefined) parts.push(`${Array.isArray(p.speed_kph) ? p.speed_kph.join("/") : fmt(p.speed_kph)} km/h`);
  if (p.beta_deg?.count) parts.push(`β ${p.beta_deg.start}..${p.beta_deg.stop} (${p.beta_deg.count})`);
  if (p.steer_deg?.count) parts.push(`δ ${p.steer_deg.start}..${p.steer_deg.stop} (${p.steer_deg.count})`);
  if (p.rack_mm?.count) parts.push(`rack ${p.rack_mm.start}..${p.rack_mm.stop} mm (${p.rack_mm.count})`);
  if (typeof p.ay_mps2 === "number") parts.push(`ay ${fmt(p.ay_mps2 / STANDARD_GRAVITY_MPS2, 3)} g`);
  if (typeof p.tangential_accel_mps2 === "number" && p.tangential_accel_mps2 !== 0) parts.push(`at ${fmt(p.tangential_accel_mps2 / STANDARD_GRAVITY_MPS2, 3)} g`);
  if (typeof p.throttle === "number" && p.throttle !== 0) parts.push(`u ${p.throttle}`);
  if (p.parameter) parts.unshift(`${p.parameter} × ${Array.isArray(p.values) ? p.values.length : "?"}`);
  return parts.join(", ");
}

/**
 * A table of jobs with links to their results; with `compare`, checkboxes and a Compare button.
 * @param {Object[]} jobs JobPublic bodies.
 * @param {Object} options `compare` (bool), `names` (setup id -> name).
 */
export function jobsTable(jobs, options = {}) {
  if (!jobs.length) return el("p", { class: "muted" }, "No results yet: start a computation.");
  const sorted = jobs.slice().sort((a, b) => b.id - a.id);
  const compareButton = el("button", { type: "button", class: "primary", disabled: true, "data-testid": "compare-selected" }, "Compare selected");
  const checked = new Set();
  const rows = sorted.map((job) => {
    const box = el("input", {
      type: "checkbox",
      "aria-label": `select job ${job.id} for comparison`,
      disabled: job.status !== "done",
      "data-job-id": job.id,
      onchange: (event) => {
        if (event.target.checked) checked.add(job.id);
        else checked.delete(job.id);
        compareButton.disabled = checked.size < 2;
      },
    });
    return el(
      "tr",
      { "data-job-id": job.id },
      options.compare ? el("td", {}, box) : null,
      el("td", { class: "num" }, job.status === "done" ? el("a", { href: `#/results/${job.id}` }, `#${job.id}`) : `#${job.id}`),
      el("td", {}, job.kind),
      options.names ? el("td", {}, el("a", { href: `#/setups/${job.setup_id}` }, options.names.get(job.setup_id) ?? `setup ${job.setup_id}`)) : null,
      el("td", { class: "num" }, `r${job.revision}`),
      el("td", {}, paramSummary(job)),
      el("td", {}, job.status, job.error ? el("div", { class: "error" }, job.error) : null),
      el("td", {}, job.author ?? ""),
      el("td", {}, formatTime(job.finished_at ?? job.created_at)),
    );
  });
  compareButton.addEventListener("click", () => {
    location.hash = `#/compare?jobs=${[...checked].sort((a, b) => a - b).join(",")}`;
  });
  const headers = [
    ...(options.compare ? ["Pick"] : []),
    "Job",
    "Kind",
    ...(options.names ? ["Setup"] : []),
    "Rev",
    "Parameters",
    "Status",
    "Author",
    "Finished",
  ];
  return el("div", {}, table(headers, rows, { class: "grid", "data-testid": "jobs-table" }), options.compare ? el("div", { class: "toolbar" }, compareButton) : null);
}

/** #/results — every job of every setup; pick results to compare. */
export async function renderResults(view) {
  const [jobs, setups] = await Promise.all([api.get("/api/jobs"), api.get("/api/setups?include_archived=true")]);
  const names = new Map((setups.data ?? setups).map((s) => [s.id, s.name]));
  clear(view).append(
    el(
      "section",
      { class: "panel" },
      el("h2", {}, "Results"),
      el("p", { class: "muted" }, "Tick two or more finished results of the same kind (different setups or revisions) and press “Compare selected”."),
      jobsTable(jobs.data ?? jobs, { compare: true, names }),
    ),
  );
}
