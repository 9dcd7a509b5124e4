// Setup library: every setup with its latest revision, and one setup's history.

import { api } from "../api.js";
import { diffSetups } from "../diff.js";
import { clear, el, formatTime, setStatus, table } from "../dom.js";
import { unitOfPath } from "../setup-fields.js";
import { fmt, toDisplay } from "../units.js";
import { jobsTable, runPanel } from "./run.js";
import { tagsOf } from "./editor.js";

/** #/setups — the library listing. */
export async function renderLibrary(view, query) {
  const showArchived = query.get("archived") === "1";
  const listing = await api.get(`/api/setups${showArchived ? "?include_archived=true" : ""}`);
  const setups = listing.data ?? listing;
  // The listing has no bodies; fetch the latest revisions for notes and tags.
  const details = await Promise.all(setups.map((s) => api.get(`/api/setups/${s.id}`)));
  clear(view);
  const toggle = el(
    "label",
    { class: "inline" },
    el("input", {
      type: "checkbox",
      checked: showArchived,
      onchange: (event) => {
        location.hash = event.target.checked ? "#/setups?archived=1" : "#/setups";
      },
    }),
    " show archived",
  );
  const rows = details
    .filter((detail) => showArchived || !detail.archived)
    .map((detail) => {
      const latest = detail.latest ?? {};
      const body = latest.setup ?? {};
      return el(
        "tr",
        { class: detail.archived ? "archived" : "", "data-setup-id": detail.id },
        el("td", {}, el("a", { href: `#/setups/${detail.id}` }, detail.name)),
        el("td", { class: "num" }, `r${detail.revision}`),
        el("td", {}, latest.author ?? detail.author),
        el("td", {}, formatTime(latest.created_at ?? detail.created_at)),
        el("td", {}, tagsOf(body).map((tag) => el("span", { class: "tag" }, tag))),
        el("td", { class: "notes" }, body.notes ?? "", latest.note ? el("div", { class: "muted" }, `r${latest.revision}: ${latest.note}`) : null),
        el(
          "td",
          { class: "actions" },
          el("a", { href: `#/setups/${detail.id}`, class: "button" }, "Open / run"),
          el("a", { href: `#/edit/${detail.id}`, class: "button" }, "Edit"),
        ),
      );
    });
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
      rows.length
        ? table(["Name", "Rev", "Author", "Time", "Tags", "Notes", ""], rows, { class: "grid", "data-testid": "setup-table" })
        : el("p", {}, "No setups yet. Create one with “New setup”."),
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

/** A highlighted table of differing parameters, one column per setup. */
export function diffTable(headers, setups, testid = "param-diff", tyreNames = new Map()) {
  const rows = diffSetups(setups);
  if (!rows.length) return el("p", { class: "muted", "data-testid": testid }, "No parameter differences.");
  return table(
    ["Parameter", ...headers],
    rows.map(({ path, values }) =>
      el(
        "tr",
        { class: "changed" },
        el("th", { scope: "row" }, path),
        values.map((value, k) => el("td", { class: k > 0 && JSON.stringify(value) !== JSON.stringify(values[0]) ? "diff" : "" }, parameterText(path, value, tyreNames))),
      ),
    ),
    { class: "grid diff-table", "data-testid": testid },
  );
}

/** #/setups/:id — latest revision, run panel, revision history with diffs, results. */
export async function renderSetup(view, id) {
  const [detail, revisions, jobs, tyres] = await Promise.all([
    api.get(`/api/setups/${id}`),
    api.get(`/api/setups/${id}/revisions`),
    api.get(`/api/jobs?setup_id=${id}`),
    api.get("/api/tyres"),
  ]);
  const tyreNames = new Map((tyres.data ?? tyres).map((t) => [t.sha256, t.filename]));
  const latest = detail.latest;
  const revisionList = (revisions.data ?? revisions).slice().sort((a, b) => b.revision - a.revision);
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
    history.append(
      el(
        "div",
        { class: "revision" },
        el(
          "div",
          { class: "revision-head" },
          el("strong", {}, `r${revision.revision}`),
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
        ),
        diffHolder,
      ),
    );
  }

  const results = el("div", {}, jobsTable(jobs.data ?? jobs, { compare: true }));
  // A finished job refreshes the result history only: the run panel keeps its live rows.
  const refreshResults = async () => {
    const latestJobs = await api.get(`/api/jobs?setup_id=${id}`);
    clear(results).append(jobsTable(latestJobs.data ?? latestJobs, { compare: true }));
  };
  view.append(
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
      ),
      tagsOf(latest.setup).map((tag) => el("span", { class: "tag" }, tag)),
    ),
    runPanel(detail, refreshResults),
    el("section", { class: "panel" }, el("h3", {}, "Results of this setup"), results),
    el("section", { class: "panel" }, el("h3", {}, "Revision history"), history),
  );
}
