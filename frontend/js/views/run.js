// Run panel: start any job kind (forms in run-forms.js, run-lap.js, run-studies.js); live
// progress; cancel; the result opens when done. Job tables.

import { ApiError, api } from "../api.js";
import { conditionsText, kindTitle, progressUnits } from "../conditions.js";
import { clear, el, formatTime, setStatus, table } from "../dom.js";
import { fmt, inG } from "../units.js";
import { kindForm } from "./run-forms.js";
import { studyForm } from "./run-studies.js";

const TERMINAL = new Set(["done", "failed", "cancelled"]);

/** The form of a kind: studies and optimisations have their own (they hold another kind's). */
function formFor(kind, setup) {
  return kind === "study" || kind === "optimise" ? studyForm(kind, setup) : kindForm(kind, setup);
}

/**
 * A job that ended with a result to show: done, or a study or optimisation cancelled part way
 * (it keeps the samples it finished; `job.result` says a result was stored).
 */
export function hasResult(job) {
  return job.status === "done" || (job.status === "cancelled" && Boolean(job.result));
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
  // Grid points of most kinds; samples of a study, evaluations of an optimisation.
  const { unit, total } = progressUnits(job);
  const running = job.status === "running" || job.status === "queued";
  const seconds = startedAt ? Math.round((Date.now() - startedAt) / 1000) : null;
  const detail = [
    total ? `${Math.round(total * (job.progress ?? 0))} of ${total} ${unit}` : null,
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
    ["lap", "Lap time on a track"],
    ["study", "Study (design of experiments, sensitivity)"],
    ["optimise", "Optimisation (best setup under constraints)"],
  ];
  const kindSelect = el("select", { id: "run-kind" }, kinds.map(([value, label]) => el("option", { value }, label)));
  const paramsHolder = el("div", { class: "params" });
  const setup = detail.latest?.setup ?? null;
  let form = formFor("ymd", setup);
  paramsHolder.append(form.node);
  kindSelect.addEventListener("change", () => {
    form = formFor(kindSelect.value, setup);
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
      // A form may need the service first (a lap's track upload): params() may be a promise.
      const params = await form.params();
      job = await api.post("/api/jobs", { setup_id: detail.id, revision: detail.revision, kind: kindSelect.value, params });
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
    row.append(el("strong", {}, `Job ${job.id} (${job.kind})`), statusHolder, cancel);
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
        // The event stream carries the state only: the job says whether a result was kept.
        const ended = update.status === "cancelled" ? await api.get(`/api/jobs/${job.id}`) : last;
        if (hasResult(ended)) {
          const link = el("a", { href: `#/results/${job.id}`, class: "button primary", "data-testid": "open-result" }, "Open result");
          row.append(link);
          setStatus(`Job ${job.id} ${ended.status}`);
          const result = row.isConnected ? await openResult(opened, job.id) : null;
          if (result && isPartial(ended, result)) {
            link.textContent = "Open result (partial)";
            setStatus(`Job ${job.id} cancelled part way: the samples it finished are shown`);
          }
        }
        onFinished?.(update);
      }
    });
  });
  return el("div", {}, panel, opened);
}

/** A result cancelled part way (a study's or an optimisation's finished samples). */
function isPartial(job, result) {
  return job.status === "cancelled" || result?.cancelled === true || result?.stop_reason === "cancelled";
}

/** A banner for a result that is only part of what was asked for (cancelled part way). */
export function partialNote(job, result) {
  if (!isPartial(job, result)) return null;
  const what = job.kind === "optimise" ? "evaluations" : "samples";
  return el("p", { class: "warning", role: "status", "data-testid": "result-partial" }, `Cancelled part way: this result keeps the ${what} that finished before the cancel.`);
}

/** The viewer of a finished job, opened in place under the run panel; its result. */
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
      partialNote(job, result),
      body,
    ),
  );
  renderResultBody(body, job.kind, result, revision.setup, name, job);
  return result;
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
  [
    "Lap [s]",
    (job) => {
      const value = job.result?.metrics?.lap_time_s;
      return typeof value === "number" ? fmt(value, 6) : "";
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
      el("td", { class: "num" }, hasResult(job) ? el("a", { href: `#/results/${job.id}` }, `#${job.id}`) : `#${job.id}`),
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
