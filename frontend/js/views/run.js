// Run panel: start YMD, g-g-V and weight-transfer jobs; live progress; cancel. Job tables.

import { ApiError, api } from "../api.js";
import { conditionsText, kindTitle } from "../conditions.js";
import { clear, el, formatTime, setStatus, table } from "../dom.js";
import { FIELD_GROUPS } from "../setup-fields.js";
import { STANDARD_GRAVITY_MPS2, fmt, fromDisplay, inG } from "../units.js";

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

function progressView(job, startedAt) {
  const percent = Math.round(100 * (job.progress ?? 0));
  const points = job.grid_points ?? null;
  const running = job.status === "running" || job.status === "queued";
  const seconds = startedAt ? Math.round((Date.now() - startedAt) / 1000) : null;
  const detail = [
    points ? `${Math.round(points * (job.progress ?? 0))} of ${points} points` : null,
    running && seconds !== null ? `${seconds} s` : null,
  ].filter(Boolean);
  // No value: an indeterminate (moving) bar until the first progress arrives.
  const bar = el("progress", { max: "100", "aria-label": `job ${job.id} progress` });
  if (!running || percent > 0) bar.value = percent;
  return el(
    "div",
    { class: "job-progress", "data-status": job.status },
    bar,
    el("span", { class: "status", "data-testid": "job-status" }, `${job.status} ${percent} %`),
    detail.length ? el("span", { class: "muted", "data-testid": "job-detail" }, `(${detail.join(", ")})`) : null,
    job.error ? el("span", { class: "error" }, job.error) : null,
  );
}

/** The run panel of a setup (latest revision); a finished job's result opens below it. */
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
  const opened = el("div", { "data-testid": "run-result" });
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
      errors.textContent = error instanceof ApiError ? error.message : String(error.message ?? error);
      errors.hidden = false;
      return;
    }
    const startedAt = Date.now();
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
    let last = job;
    const statusHolder = el("div", {}, progressView(job, startedAt));
    row.append(el("strong", {}, `Job ${job.id} (${kindSelect.value})`), statusHolder, cancel);
    live.prepend(row);
    // The elapsed time moves even while the service has no new progress to report.
    const ticker = setInterval(() => {
      if (!row.isConnected || TERMINAL.has(last.status)) clearInterval(ticker);
      else clear(statusHolder).append(progressView(last, startedAt));
    }, 1000);
    followJob(job.id, async (update) => {
      last = { ...job, ...update };
      clear(statusHolder).append(progressView(last, startedAt));
      if (TERMINAL.has(update.status)) {
        clearInterval(ticker);
        cancel.remove();
        if (update.status === "done") {
          row.append(el("a", { href: `#/results/${job.id}`, class: "button primary", "data-testid": "open-result" }, "Open result"));
          setStatus(`Job ${job.id} done`);
          if (row.isConnected) await openResult(opened, job.id);
        }
        onFinished?.(update);
      }
    });
  });
  return el("div", {}, panel, opened);
}

/** The viewer of a finished job, opened in place under the run panel. */
async function openResult(holder, jobId) {
  const { renderResultBody } = await import("./result.js");
  const [job, result] = await Promise.all([api.get(`/api/jobs/${jobId}`), api.get(`/api/jobs/${jobId}/result`)]);
  const revision = await api.get(`/api/setups/${job.setup_id}/revisions/${job.revision}`);
  const name = `${revision.name} r${job.revision}`;
  const body = el("div", { "data-testid": `result-${job.kind}` });
  clear(holder).append(
    el(
      "section",
      { class: "panel opened-result" },
      el(
        "div",
        { class: "panel-head" },
        el("h3", {}, `Result of job ${job.id}: ${kindTitle(job.kind)} — `, el("span", {}, name)),
        el("a", { href: `#/results/${job.id}`, class: "button" }, "Open on its own page"),
      ),
      el("p", { class: "muted" }, conditionsText(job.params)),
      body,
    ),
  );
  renderResultBody(body, job.kind, result, revision.setup, name, job);
}

// Key metrics of a result as list columns: [header, pick(job) -> text].
const KEY_COLUMNS = [
  [
    "Grip [g]",
    (job) => {
      const m = job.result?.metrics ?? {};
      if (typeof m.max_trim_ay_mps2 === "number") return fmt(inG(m.max_trim_ay_mps2));
      const lateral = Object.keys(m).find((k) => k.startsWith("lateral_limit_") && k.endsWith("_mps2"));
      if (lateral && typeof m[lateral] === "number") return `${fmt(inG(m[lateral]))} (${lateral.replace(/^lateral_limit_|_mps2$/g, "").replace("kph", " km/h")})`;
      const circle = Object.keys(m).find((k) => k.startsWith("circle_") && k.endsWith("_limit_ay_mps2"));
      return circle && typeof m[circle] === "number" ? fmt(inG(m[circle])) : "";
    },
  ],
  [
    "Limit N [N·m]",
    (job) => {
      const value = job.result?.metrics?.limit_yaw_moment_Nm;
      return typeof value === "number" ? fmt(value) : "";
    },
  ],
  [
    "US gradient [deg/g]",
    (job) => {
      const value = job.result?.metrics?.understeer_gradient_deg_per_g;
      return typeof value === "number" ? fmt(value, 3) : "";
    },
  ],
  [
    "LLTD front [%]",
    (job) => {
      const value = job.result?.metrics?.lltd_front;
      return typeof value === "number" ? fmt(100 * value, 3) : "";
    },
  ],
];

/**
 * A table of jobs with links to their results; with `compare`, checkboxes and a Compare button.
 * @param {Object[]} jobs JobPublic bodies.
 * @param {Object} options `compare` (bool), `names` (setup id -> name), `checked` (a Set of
 *   job ids kept across pages).
 */
export function jobsTable(jobs, options = {}) {
  if (!jobs.length) return el("p", { class: "muted" }, "No results yet: start a computation.");
  const sorted = jobs.slice().sort((a, b) => b.id - a.id);
  const compareButton = el("button", { type: "button", class: "primary", disabled: true, "data-testid": "compare-selected" }, "Compare selected");
  const checked = options.checked ?? new Set();
  const sync = () => {
    compareButton.disabled = checked.size < 2;
    compareButton.textContent = checked.size ? `Compare selected (${checked.size})` : "Compare selected";
  };
  const rows = sorted.map((job) => {
    const box = el("input", {
      type: "checkbox",
      "aria-label": `select job ${job.id} for comparison`,
      disabled: job.status !== "done",
      checked: checked.has(job.id),
      "data-job-id": job.id,
      onchange: (event) => {
        if (event.target.checked) checked.add(job.id);
        else checked.delete(job.id);
        sync();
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
      el("td", {}, conditionsText(job.params)),
      KEY_COLUMNS.map(([, pick]) => el("td", { class: "num" }, pick(job))),
      el("td", {}, job.status, job.error ? el("div", { class: "error" }, job.error) : null),
      el("td", {}, job.author ?? ""),
      el("td", {}, formatTime(job.finished_at ?? job.created_at)),
    );
  });
  compareButton.addEventListener("click", () => {
    location.hash = `#/compare?jobs=${[...checked].sort((a, b) => a - b).join(",")}`;
  });
  sync();
  const headers = [
    ...(options.compare ? ["Pick"] : []),
    "Job",
    "Kind",
    ...(options.names ? ["Setup"] : []),
    "Rev",
    "Conditions",
    ...KEY_COLUMNS.map(([header]) => header),
    "Status",
    "Author",
    "Finished",
  ];
  return el("div", {}, table(headers, rows, { class: "grid", "data-testid": "jobs-table" }), options.compare ? el("div", { class: "toolbar" }, compareButton) : null);
}

const PAGE_SIZE = 50;

/**
 * The team's jobs, newest first, with filters (kind, status, text in the setup name, author or
 * conditions) and pages of 50; every job of the history is reachable, not only the newest 100.
 * @param {Object} options `setupId`, `status`, `names` (setup id -> name), `compare`.
 */
export async function jobsBrowser(options = {}) {
  // Pages of 100, the list endpoints' default page, until `total` is reached.
  const jobs = await api.all("/api/jobs", { setup_id: options.setupId, status: options.status }, 100);
  const names = options.names;
  const checked = new Set();
  const holder = el("div");
  const kind = el(
    "select",
    { id: `jobs-kind${options.setupId ?? ""}`, "aria-label": "kind" },
    el("option", { value: "" }, "every kind"),
    [...new Set(jobs.map((j) => j.kind))].sort().map((k) => el("option", { value: k }, k)),
  );
  const status = el(
    "select",
    { "aria-label": "status", disabled: Boolean(options.status) },
    el("option", { value: "" }, options.status ?? "every status"),
    ["done", "running", "queued", "failed", "cancelled"].map((k) => el("option", { value: k }, k)),
  );
  const search = el("input", { type: "search", placeholder: "setup, author, conditions", "aria-label": "search results", "data-testid": "jobs-search" });
  const pager = el("div", { class: "toolbar pager", "data-testid": "jobs-pager" });
  let pageIndex = 0;
  const filtered = () => {
    const needle = search.value.trim().toLowerCase();
    return jobs.filter((job) => {
      if (kind.value && job.kind !== kind.value) return false;
      if (status.value && job.status !== status.value) return false;
      if (!needle) return true;
      const text = [names?.get(job.setup_id), job.author, conditionsText(job.params), job.kind, `#${job.id}`].join(" ").toLowerCase();
      return text.includes(needle);
    });
  };
  const render = () => {
    const rows = filtered();
    const pages = Math.max(1, Math.ceil(rows.length / PAGE_SIZE));
    pageIndex = Math.min(pageIndex, pages - 1);
    const shown = rows.slice(pageIndex * PAGE_SIZE, (pageIndex + 1) * PAGE_SIZE);
    clear(holder).append(jobsTable(shown, { compare: options.compare, names, checked }));
    clear(pager).append(
      el("button", { type: "button", disabled: pageIndex === 0, onclick: () => { pageIndex -= 1; render(); } }, "Newer"),
      el("span", { "data-testid": "jobs-range" }, rows.length ? `${pageIndex * PAGE_SIZE + 1}–${pageIndex * PAGE_SIZE + shown.length} of ${rows.length}` : "0 of 0"),
      el("button", { type: "button", disabled: pageIndex >= pages - 1, onclick: () => { pageIndex += 1; render(); } }, "Older"),
    );
  };
  for (const control of [kind, status]) control.addEventListener("change", () => { pageIndex = 0; render(); });
  search.addEventListener("input", () => { pageIndex = 0; render(); });
  render();
  return el("div", { class: "jobs-browser" }, el("div", { class: "toolbar" }, kind, status, search), holder, pager);
}

/** #/results — every job of every setup; pick results to compare. */
export async function renderResults(view) {
  const setups = await api.all("/api/setups", { include_archived: true });
  const names = new Map(setups.map((s) => [s.id, s.name]));
  const browser = await jobsBrowser({ names, compare: true });
  clear(view).append(
    el(
      "section",
      { class: "panel" },
      el("h2", {}, "Results"),
      el("p", { class: "muted" }, "Tick two or more finished results of the same kind (different setups or revisions) and press “Compare selected”."),
      browser,
    ),
  );
}
