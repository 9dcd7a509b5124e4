// Setup library: every setup with its latest revision, and one setup's history.

import { api } from "../api.js";
import { diffSetups } from "../diff.js";
import { append, clear, el, formatTime, setStatus, table } from "../dom.js";
import { labelOfPath, unitOfPath } from "../setup-fields.js";
import { fmt, toDisplay } from "../units.js";
import { tagsOf } from "./editor.js";
import { jobsBrowser, runPanel } from "./run.js";

const LIBRARY_PAGE = 50;

/** The tags a setup shows: its record's tags and the `#words` of its notes. */
export function setupTags(summary) {
  return [...new Set([...(summary.tags ?? []), ...tagsOf({ notes: summary.notes ?? summary.latest?.setup?.notes })])];
}

/**
 * #/setups — the library listing: one request per page of setups (issue 16: not one per
 * setup), filtered by car, event, session, tag and a text search on the service.
 */
export async function renderLibrary(view, query) {
  const showArchived = query.get("archived") === "1";
  const filters = Object.fromEntries(["q", "car", "event", "session", "tag"].map((key) => [key, query.get(key) ?? ""]));
  const offset = Math.max(0, Number(query.get("offset") ?? 0) || 0);
  const { data: setups, total } = await api.page("/api/setups", {
    include_archived: showArchived ? "true" : undefined,
    ...filters,
    limit: LIBRARY_PAGE,
    offset,
  });
  clear(view);
  const go = (changes) => {
    const next = new URLSearchParams(query);
    for (const [key, value] of Object.entries(changes)) {
      if (value === "" || value === null || value === undefined || value === false) next.delete(key);
      else next.set(key, String(value));
    }
    if (!("offset" in changes)) next.delete("offset");
    const text = next.toString();
    location.hash = text ? `#/setups?${text}` : "#/setups";
  };
  const toggle = el(
    "label",
    { class: "inline" },
    el("input", { type: "checkbox", checked: showArchived, onchange: (event) => go({ archived: event.target.checked ? "1" : "" }) }),
    " show archived",
  );
  const inputs = {};
  const filterForm = el(
    "form",
    { class: "toolbar filters", "data-testid": "library-filters", role: "search" },
    [
      ["q", "Search", "name, car, event, tags, notes"],
      ["car", "Car", ""],
      ["event", "Event", ""],
      ["session", "Session", ""],
      ["tag", "Tag", ""],
    ].map(([key, label, placeholder]) => {
      inputs[key] = el("input", { type: key === "q" ? "search" : "text", id: `filter-${key}`, value: filters[key], placeholder, size: key === "q" ? 24 : 10 });
      return el("label", { class: "inline", for: `filter-${key}` }, `${label} `, inputs[key]);
    }),
    el("button", { type: "submit" }, "Filter"),
  );
  filterForm.addEventListener("submit", (event) => {
    event.preventDefault();
    go(Object.fromEntries(Object.entries(inputs).map(([key, input]) => [key, input.value.trim()])));
  });
  const filterLink = (key, value) => (value ? el("a", { href: "#", onclick: (event) => { event.preventDefault(); go({ [key]: value }); } }, value) : "");
  const rows = setups.map((setup) =>
    el(
      "tr",
      { class: setup.archived ? "archived" : "", "data-setup-id": setup.id },
      el("td", {}, el("a", { href: `#/setups/${setup.id}` }, setup.name)),
      el("td", {}, filterLink("car", setup.car)),
      el("td", {}, filterLink("event", setup.event), setup.session ? " · " : "", filterLink("session", setup.session)),
      el("td", { class: "num" }, `r${setup.revision}`),
      el("td", {}, setup.latest_author ?? setup.author),
      el("td", {}, formatTime(setup.latest_created_at ?? setup.created_at)),
      el("td", {}, setupTags(setup).map((tag) => el("span", { class: "tag" }, tag))),
      el("td", { class: "notes" }, setup.notes ?? "", setup.latest_note ? el("div", { class: "muted" }, `r${setup.revision}: ${setup.latest_note}`) : null),
      el(
        "td",
        { class: "actions" },
        el("a", { href: `#/setups/${setup.id}`, class: "button" }, "Open / run"),
        el("a", { href: `#/edit/${setup.id}`, class: "button" }, "Edit"),
      ),
    ),
  );
  const pager = el(
    "div",
    { class: "toolbar pager", "data-testid": "library-pager" },
    el("button", { type: "button", disabled: offset === 0, onclick: () => go({ offset: Math.max(0, offset - LIBRARY_PAGE) || "" }) }, "Previous"),
    el("span", {}, total ? `${offset + 1}–${offset + setups.length} of ${total}` : "0 of 0"),
    el("button", { type: "button", disabled: offset + setups.length >= total, onclick: () => go({ offset: offset + LIBRARY_PAGE }) }, "Next"),
  );
  const filtered = Object.values(filters).some(Boolean);
  view.append(
    el(
      "section",
      { class: "panel" },
      el(
        "div",
        { class: "panel-head" },
        el("h2", {}, "Setup library"),
        el("div", { class: "toolbar" }, toggle, el("a", { href: "#/edit/new", class: "button primary" }, "New setup")),
      ),
      el(
        "p",
        { class: "muted" },
        "Open a setup to run a yaw moment diagram, g-g-V envelopes or a weight-transfer breakdown. To compare setups, go to ",
        el("a", { href: "#/compare" }, "Compare"),
        ", tick them and press “Run and compare”.",
      ),
      filterForm,
      rows.length
        ? table(["Name", "Car", "Event · session", "Rev", "Author", "Time", "Tags", "Notes", ""], rows, { class: "grid", "data-testid": "setup-table" })
        : el("p", {}, filtered ? "No setup matches these filters." : "No setups yet. Create one with “New setup”."),
      total > LIBRARY_PAGE || offset > 0 ? pager : null,
    ),
  );
}

/**
 * A setup value for diff tables: in the field's display unit, tyre hashes with their file name.
 * @param {Map<string, string>} [tyreNames] sha256 -> file name of the tyre library.
 */
export function parameterText(path, value, tyreNames = new Map()) {
  if (value === undefined || value === null) return "—";
  if (path.endsWith("tir_sha256") && typeof value === "string") {
    return tyreNames.has(value) ? `${tyreNames.get(value)} (${value.slice(0, 8)})` : value;
  }
  const unit = unitOfPath(path);
  if (typeof value === "number" && unit !== null) return `${fmt(toDisplay(value, unit), 6)}${unit ? ` ${unit}` : ""}`;
  return typeof value === "object" ? JSON.stringify(value) : String(value);
}

/**
 * A highlighted table of differing parameters, one column per setup.
 * @param {Object} [options] `delta`: add a Δ column (last less first, in the field's unit) and a
 *   column of field labels.
 */
export function diffTable(headers, setups, testid = "param-diff", tyreNames = new Map(), options = {}) {
  const rows = diffSetups(setups);
  if (!rows.length) return el("p", { class: "muted", "data-testid": testid }, "No parameter differences.");
  const delta = (path, values) => {
    const [a, b] = [values[0], values[values.length - 1]];
    if (typeof a !== "number" || typeof b !== "number") return "";
    const unit = unitOfPath(path);
    const change = unit ? toDisplay(b, unit) - toDisplay(a, unit) : b - a;
    const text = fmt(Number(change.toPrecision(10)), 6);
    return `${change > 0 ? "+" : ""}${text}${unit ? ` ${unit}` : ""}`;
  };
  return table(
    ["Parameter", ...headers, ...(options.delta ? [`Δ (${headers[headers.length - 1]} − ${headers[0]})`, "Field"] : [])],
    rows.map(({ path, values }) =>
      el(
        "tr",
        { class: "changed" },
        el("th", { scope: "row" }, path),
        values.map((value, k) => el("td", { class: k > 0 && JSON.stringify(value) !== JSON.stringify(values[0]) ? "diff" : "" }, parameterText(path, value, tyreNames))),
        options.delta ? [el("td", { class: "num delta" }, delta(path, values)), el("td", { class: "muted" }, labelOfPath(path) === path ? "" : labelOfPath(path))] : null,
      ),
    ),
    { class: "grid diff-table", "data-testid": testid },
  );
}

/** The car, event, session and tags of a setup's record, editable in place (no revision). */
function recordForm(detail, onSaved) {
  const fields = [
    ["car", "Car"],
    ["event", "Event"],
    ["session", "Session"],
  ].map(([key, label]) => [key, el("input", { type: "text", id: `record-${key}`, value: detail[key] ?? "", size: 14, maxlength: 200 }), label]);
  const tags = el("input", { type: "text", id: "record-tags", value: (detail.tags ?? []).join(", "), size: 24, placeholder: "wet, baseline" });
  const save = el("button", { type: "submit", id: "record-save" }, "Save filing");
  const form = el(
    "form",
    { class: "toolbar record", "data-testid": "setup-record" },
    fields.map(([, input, label]) => el("label", { class: "inline", for: input.id }, `${label} `, input)),
    el("label", { class: "inline", for: tags.id }, "Tags ", tags),
    save,
  );
  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    const body = Object.fromEntries(fields.map(([key, input]) => [key, input.value.trim()]));
    body.tags = tags.value.split(/[,;]/).map((t) => t.trim()).filter(Boolean);
    try {
      await api.patch(`/api/setups/${detail.id}`, body);
      setStatus(`Filed ${detail.name}: ${[body.car, body.event, body.session].filter(Boolean).join(" · ") || "no car/event"}`);
      onSaved();
    } catch (error) {
      setStatus(String(error.message ?? error), "error");
    }
  });
  return form;
}

/** Two revisions picked freely, their differences with a Δ column. */
function revisionCompare(id, revisionList, loadBody, tyreNames) {
  const numbers = revisionList.map((r) => r.revision).sort((a, b) => a - b);
  const pick = (idText, selected) =>
    el("select", { id: idText }, numbers.map((n) => el("option", { value: n, selected: n === selected }, `r${n}`)));
  const from = pick("diff-from", numbers[0]);
  const to = pick("diff-to", numbers[numbers.length - 1]);
  const holder = el("div", { "data-testid": "revision-compare" });
  const show = async () => {
    const [a, b] = [Number(from.value), Number(to.value)];
    const [before, after] = await Promise.all([loadBody(a), loadBody(b)]);
    clear(holder).append(diffTable([`r${a}`, `r${b}`], [before, after], "diff-any", tyreNames, { delta: true }));
  };
  from.addEventListener("change", show);
  to.addEventListener("change", show);
  if (numbers.length > 1) show();
  return el(
    "section",
    { class: "panel" },
    el("h3", {}, "Compare two revisions"),
    el("div", { class: "toolbar" }, el("label", { for: from.id }, "From "), from, el("label", { for: to.id }, " to "), to),
    holder,
  );
}

/** #/setups/:id — latest revision, record, run panel, results, revision history with diffs. */
export async function renderSetup(view, id) {
  const [detail, revisions, tyres] = await Promise.all([
    api.get(`/api/setups/${id}`),
    api.all(`/api/setups/${id}/revisions`),
    api.all("/api/tyres"),
  ]);
  const tyreNames = new Map(tyres.map((t) => [t.sha256, t.filename]));
  const latest = detail.latest;
  const revisionList = revisions.slice().sort((a, b) => b.revision - a.revision);
  clear(view);

  const archiveButton = el(
    "button",
    {
      type: "button",
      onclick: async () => {
        const action = detail.archived ? "restore" : "archive";
        await api.post(`/api/setups/${id}/${action}`);
        setStatus(`${detail.name} ${detail.archived ? "restored" : "archived"}`);
        renderSetup(view, id);
      },
    },
    detail.archived ? "Restore" : "Archive",
  );

  const history = el("div", { class: "history", "data-testid": "revision-history" });
  const bodies = new Map([[latest.revision, latest.setup]]);
  const loadBody = async (n) => {
    if (!bodies.has(n)) bodies.set(n, (await api.get(`/api/setups/${id}/revisions/${n}`)).setup);
    return bodies.get(n);
  };
  for (const revision of revisionList) {
    const diffHolder = el("div", { class: "diff-holder" });
    const parent = revision.parent_revision ?? (revision.revision > 1 ? revision.revision - 1 : null);
    const showDiff = el(
      "button",
      {
        type: "button",
        "aria-expanded": "false",
        onclick: async (event) => {
          const button = event.currentTarget;
          if (button.getAttribute("aria-expanded") === "true") {
            clear(diffHolder);
            button.setAttribute("aria-expanded", "false");
            return;
          }
          const [before, after] = await Promise.all([loadBody(parent), loadBody(revision.revision)]);
          clear(diffHolder).append(diffTable([`r${parent}`, `r${revision.revision}`], [before, after], `diff-r${revision.revision}`, tyreNames));
          button.setAttribute("aria-expanded", "true");
        },
      },
      `Diff to r${parent}`,
    );
    const revert =
      revision.revision === latest.revision
        ? null
        : el(
            "button",
            {
              type: "button",
              "data-testid": `revert-r${revision.revision}`,
              onclick: async () => {
                if (!window.confirm(`Make a new revision r${latest.revision + 1} with the setup of r${revision.revision}?`)) return;
                const made = await api.post(`/api/setups/${id}/revisions/${revision.revision}/revert`, {
                  author: localStorage.getItem("cornerlab.author") || null,
                });
                setStatus(`${detail.name}: r${made.revision} reverts to r${revision.revision}`);
                renderSetup(view, id);
              },
            },
            `Revert to r${revision.revision}`,
          );
    const based = revision.based_on_revision && revision.based_on_revision !== parent ? el("span", { class: "muted" }, ` (edited from r${revision.based_on_revision})`) : null;
    history.append(
      el(
        "div",
        { class: "revision" },
        el(
          "div",
          { class: "revision-head" },
          el("strong", {}, `r${revision.revision}`),
          based,
          " ",
          el("span", {}, revision.author),
          " · ",
          el("span", { class: "muted" }, formatTime(revision.created_at)),
          " · ",
          el("span", { class: "note" }, revision.note || "(no note)"),
          " ",
          parent ? showDiff : null,
          " ",
          el("a", { href: `#/edit/${id}?revision=${revision.revision}`, class: "button" }, "Edit from here"),
          " ",
          el("a", { href: `#/sheets?revisions=${id}:${revision.revision}`, class: "button" }, "Sheet"),
          " ",
          el("a", { href: `#/edit/new?from=${id}&revision=${revision.revision}`, class: "button" }, "Copy"),
          " ",
          revert,
        ),
        diffHolder,
      ),
    );
  }

  const results = el("div", {}, await jobsBrowser({ setupId: id, compare: true }));
  // A finished job refreshes the result history only: the run panel keeps its live rows.
  const refreshResults = async () => {
    clear(results).append(await jobsBrowser({ setupId: id, compare: true }));
  };
  const source = detail.source_setup_id
    ? el("span", {}, " Copied from ", el("a", { href: `#/setups/${detail.source_setup_id}` }, `setup ${detail.source_setup_id} r${detail.source_revision}`), ".")
    : null;
  append(view, [
    el(
      "section",
      { class: "panel" },
      el(
        "div",
        { class: "panel-head" },
        el("h2", {}, detail.name, detail.archived ? el("span", { class: "tag" }, "archived") : null),
        el(
          "div",
          { class: "toolbar" },
          el("a", { href: `#/edit/${id}`, class: "button primary" }, "Edit (new revision)"),
          el("a", { href: `#/edit/new?from=${id}`, class: "button" }, "Copy as new setup"),
          el("a", { href: `#/sheets?revisions=${id}:${latest.revision}`, class: "button" }, "Setup sheet"),
          archiveButton,
        ),
      ),
      el(
        "p",
        {},
        `Latest r${latest.revision} by `,
        el("span", {}, latest.author),
        `, ${formatTime(latest.created_at)}. `,
        el("span", { class: "notes" }, latest.setup?.notes ?? ""),
        source,
      ),
      setupTags(detail).map((tag) => el("span", { class: "tag" }, tag)),
      recordForm(detail, () => renderSetup(view, id)),
    ),
    runPanel(detail, refreshResults),
    el("section", { class: "panel" }, el("h3", {}, "Results of this setup"), results),
    el("section", { class: "panel" }, el("h3", {}, "Revision history"), history),
    revisionList.length > 1 ? revisionCompare(id, revisionList, loadBody, tyreNames) : null,
  ]);
}
