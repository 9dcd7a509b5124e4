// Setup editor: grouped fields in engineering units, stored as SI; the service's 422 detail is
// shown next to the field it names; tyre files are uploaded to the tyre library.

import { ApiError, api } from "../api.js";
import { clear, el, navigation, setStatus } from "../dom.js";
import {
  DIFFERENTIAL_TYPES,
  FIELD_GROUPS,
  TYRE_MODEL_FIELDS,
  deletePath,
  getPath,
  labelOfPath,
  setPath,
  unitOfPath,
} from "../setup-fields.js";
import { displayMessage, fromDisplay, parseDecimal, toDisplay } from "../units.js";

const MF_SCALING_KEYS = ["LMUX", "LMUY", "LKY", "LKX"];

/**
 * Tags of a setup: the `#words` of its notes (the setup schema has no tag field, and notes
 * travel with every revision, so tags are versioned with the setup).
 */
export function tagsOf(setup) {
  const notes = typeof setup?.notes === "string" ? setup.notes : "";
  return [...new Set([...notes.matchAll(/(?:^|\s)#([\p{L}\p{N}_-]+)/gu)].map((m) => m[1]))];
}

function inputId(path) {
  return `field-${path.replaceAll(".", "-")}`;
}

/**
 * The editor's state: a working copy of the setup JSON that form inputs write into.
 * Untouched inputs never rewrite their value, so SI numbers survive a round trip exactly.
 */
class EditorState {
  constructor(setup) {
    this.setup = structuredClone(setup);
    this.saved = JSON.stringify(setup);
    this.errorSlots = new Map(); // path -> {slot, warning, input}
    this.typing = new Map(); // path -> message of text that is not a number
  }

  /** True while the form holds changes that are not saved. */
  dirty() {
    return this.typing.size > 0 || JSON.stringify(this.setup) !== this.saved;
  }
}

function numberInput(state, path, unit, { nullable = false, onchange } = {}) {
  const current = getPath(state.setup, path);
  const shown = typeof current === "number" ? toDisplay(current, unit) : "";
  // Text, not type=number: Chromium's number input drops a decimal comma without a word, so
  // `1450,5` became 14505 (issue 15). parseDecimal takes the comma or refuses the text clearly.
  const input = el("input", {
    type: "text",
    id: inputId(path),
    name: path,
    value: shown === null ? "" : String(shown),
    "data-path": path,
    inputmode: "decimal",
    autocomplete: "off",
    class: "number",
  });
  input.dataset.initial = input.value;
  input.addEventListener("input", () => {
    state.typing.delete(path);
    if (input.value === input.dataset.initial) {
      // Unchanged text: keep the original SI value bit for bit.
      if (current !== undefined) setPath(state.setup, path, current);
    } else {
      const { value, error } = parseDecimal(input.value);
      if (error) state.typing.set(path, error);
      else if (value === null) {
        if (nullable) setPath(state.setup, path, null);
        else deletePath(state.setup, path);
      } else setPath(state.setup, path, fromDisplay(value, unit));
    }
    onchange?.();
  });
  return input;
}

function fieldRow(state, field, control) {
  const errorSlot = el("p", { class: "field-error", id: `${inputId(field.path)}-error`, role: "alert", hidden: true });
  const warningSlot = el("p", { class: "field-warning", id: `${inputId(field.path)}-warning`, hidden: true });
  state.errorSlots.set(field.path, { slot: errorSlot, warning: warningSlot, input: control });
  control.setAttribute("aria-describedby", `${errorSlot.id} ${warningSlot.id}`);
  const unit = field.unit ? el("span", { class: "unit" }, field.unit) : null;
  return el(
    "div",
    { class: "field", "data-field": field.path },
    el("label", { for: control.id }, field.label),
    el("div", { class: "control" }, control, unit),
    errorSlot,
    warningSlot,
  );
}

function textControl(state, field, onchange) {
  const value = getPath(state.setup, field.path) ?? "";
  const attrs = { id: inputId(field.path), name: field.path, "data-path": field.path };
  const control =
    field.kind === "textarea" ? el("textarea", { ...attrs, rows: 2 }) : el("input", { ...attrs, type: "text" });
  control.value = String(value);
  control.addEventListener("input", () => {
    setPath(state.setup, field.path, control.value);
    onchange();
  });
  return control;
}

function selectControl(state, field, onchange) {
  const value = getPath(state.setup, field.path);
  const control = el(
    "select",
    { id: inputId(field.path), name: field.path, "data-path": field.path },
    field.options.map((option) => el("option", { value: option, selected: option === value }, option)),
  );
  control.addEventListener("change", () => {
    setPath(state.setup, field.path, control.value);
    onchange();
  });
  return control;
}

async function uploadTyre(file) {
  const form = new FormData();
  form.append("file", file, file.name);
  return api.post("/api/tyres", form);
}

function tyreControl(state, field, tyres, onchange) {
  const path = field.path;
  const box = el("div", { class: "tyre", id: inputId(path), tabindex: "-1", "data-path": path });
  const render = () => {
    clear(box);
    const tyre = getPath(state.setup, path) ?? { model: "mf" };
    const modelSelect = el(
      "select",
      { id: `${inputId(path)}-model`, "aria-label": `${field.label} model` },
      ["mf", "simple_mf", "linear"].map((m) => el("option", { value: m, selected: tyre.model === m }, m)),
    );
    modelSelect.addEventListener("change", () => {
      setPath(state.setup, path, { model: modelSelect.value });
      render();
      onchange();
    });
    box.append(el("div", { class: "row" }, el("label", { for: modelSelect.id }, "Model "), modelSelect));
    if (tyre.model === "mf") {
      const library = el(
        "select",
        { id: `${inputId(path)}-file`, "aria-label": `${field.label} property file` },
        el("option", { value: "" }, tyre.tir_file ? `file: ${tyre.tir_file}` : "— choose a tyre file —"),
        tyres.map((t) =>
          el("option", { value: t.sha256, selected: t.sha256 === tyre.tir_sha256 }, `${t.filename} (${t.sha256.slice(0, 8)})`),
        ),
      );
      library.addEventListener("change", () => {
        const next = { ...getPath(state.setup, path) };
        if (library.value) {
          next.tir_sha256 = library.value;
          delete next.tir_file;
        }
        setPath(state.setup, path, next);
        onchange();
      });
      const upload = el("input", { type: "file", accept: ".tir", id: `${inputId(path)}-upload`, "aria-label": `Upload ${field.label} .tir file` });
      upload.addEventListener("change", async () => {
        if (!upload.files.length) return;
        try {
          const stored = await uploadTyre(upload.files[0]);
          tyres.push({ sha256: stored.sha256, filename: stored.filename ?? upload.files[0].name });
          const next = { ...getPath(state.setup, path), tir_sha256: stored.sha256 };
          delete next.tir_file;
          setPath(state.setup, path, next);
          setStatus(`Uploaded ${upload.files[0].name}`);
          render();
          onchange();
        } catch (error) {
          showErrors(state, error instanceof ApiError ? error.fieldErrors.map((e) => ({ ...e, path })) : [{ path, message: String(error) }]);
        }
      });
      const scaling = el(
        "div",
        { class: "scaling" },
        MF_SCALING_KEYS.map((key) => {
          const input = numberInput(state, `${path}.scaling.${key}`, "", {
            onchange: () => {
              const scalingNow = getPath(state.setup, `${path}.scaling`);
              if (scalingNow && !Object.keys(scalingNow).length) deletePath(state.setup, `${path}.scaling`);
              onchange();
            },
          });
          input.placeholder = "1";
          return el("label", { class: "inline" }, `${key} `, input);
        }),
      );
      const pressure = numberInput(state, `${path}.inflation_pressure_Pa`, "kPa", { onchange });
      pressure.placeholder = "from file";
      box.append(
        el("div", { class: "row" }, el("label", { for: library.id }, "Property file "), library),
        el("div", { class: "row" }, el("label", { for: upload.id }, "or upload .tir "), upload),
        el("div", { class: "row" }, el("span", {}, "Scaling "), scaling),
        el(
          "div",
          { class: "row" },
          el("label", { for: pressure.id }, "Inflation pressure "),
          pressure,
          el("span", { class: "unit" }, "kPa"),
        ),
      );
    } else if (tyre.model === "linear") {
      for (const param of TYRE_MODEL_FIELDS.linear) {
        const input = numberInput(state, `${path}.${param.key}`, param.unit, { nullable: param.nullable, onchange });
        box.append(el("div", { class: "row" }, el("label", { for: input.id }, `${param.label} `), input, el("span", { class: "unit" }, param.unit)));
      }
    } else {
      const json = el("textarea", { rows: 4, id: `${inputId(path)}-json`, "aria-label": `${field.label} parameters (JSON)` });
      json.value = JSON.stringify(tyre, null, 1);
      json.addEventListener("change", () => {
        try {
          setPath(state.setup, path, JSON.parse(json.value));
          onchange();
        } catch (error) {
          showErrors(state, [{ path, message: `not valid JSON: ${error.message}` }]);
        }
      });
      box.append(el("div", { class: "row" }, el("label", { for: json.id }, "Parameters (JSON, SI) "), json));
    }
  };
  render();
  return box;
}

function differentialControl(state, field, onchange) {
  const path = field.path;
  const box = el("div", { class: "differential", id: inputId(path), tabindex: "-1", "data-path": path });
  const render = () => {
    clear(box);
    const diff = getPath(state.setup, path);
    const type = el(
      "select",
      { id: `${inputId(path)}-type`, "aria-label": `${field.label} type` },
      el("option", { value: "", selected: !diff }, "none (undriven)"),
      DIFFERENTIAL_TYPES.map((t) => el("option", { value: t, selected: diff?.type === t }, t)),
    );
    type.addEventListener("change", () => {
      if (!type.value) deletePath(state.setup, path);
      else setPath(state.setup, path, { preload_Nm: 0, ramp_coefficient: 0, ...diff, type: type.value });
      render();
      onchange();
    });
    box.append(type);
    if (diff?.type === "lsd") {
      const preload = numberInput(state, `${path}.preload_Nm`, "N·m", { onchange });
      const ramp = numberInput(state, `${path}.ramp_coefficient`, "", { onchange });
      const coast = numberInput(state, `${path}.coast_ramp_coefficient`, "", { onchange });
      coast.placeholder = "= ramp";
      box.append(
        el("label", { class: "inline", for: preload.id }, " preload "),
        preload,
        el("span", { class: "unit" }, "N·m"),
        el("label", { class: "inline", for: ramp.id }, " ramp "),
        ramp,
        el("label", { class: "inline", for: coast.id }, " coast ramp "),
        coast,
      );
    }
  };
  render();
  return box;
}

/** The form field a location belongs to: the longest field path that is a prefix of it. */
function slotPath(state, path) {
  let prefix = path;
  while (prefix && !state.errorSlots.has(prefix)) prefix = prefix.includes(".") ? prefix.slice(0, prefix.lastIndexOf(".")) : "";
  return prefix;
}

/** A service message in the field's display unit, e.g. "must be > 0 N/mm (got -50)". */
function inDisplayUnits(path, message) {
  const unit = unitOfPath(path);
  return unit ? displayMessage(message, unit) : message;
}

/**
 * Clear all messages, then show each error next to the field it names (longest path prefix),
 * in the field's display unit, and list them above the form by field label.
 */
export function showErrors(state, errors) {
  const all = [...errors, ...[...state.typing].map(([path, message]) => ({ path, message, local: true }))];
  for (const { slot, input } of state.errorSlots.values()) {
    slot.hidden = true;
    slot.textContent = "";
    input.removeAttribute("aria-invalid");
    slot.closest(".field")?.classList.remove("invalid");
  }
  const unplaced = [];
  const shown = [];
  for (const error of all) {
    const path = slotPath(state, error.path);
    const message = error.local ? error.message : inDisplayUnits(error.path, error.message);
    shown.push({ ...error, message, field: path });
    const entry = state.errorSlots.get(path);
    if (!entry) {
      unplaced.push(error);
      continue;
    }
    const detail = error.path !== path ? `${error.path.slice(path.length + 1)}: ${message}` : message;
    if (!entry.slot.textContent.includes(detail)) {
      entry.slot.textContent = entry.slot.textContent ? `${entry.slot.textContent}; ${detail}` : detail;
    }
    entry.slot.hidden = false;
    entry.input.setAttribute("aria-invalid", "true");
    entry.slot.closest(".field")?.classList.add("invalid");
  }
  const summary = document.getElementById("editor-errors");
  if (summary) {
    clear(summary);
    summary.hidden = shown.length === 0;
    if (shown.length) {
      summary.append(
        el("strong", {}, `${shown.length} problem${shown.length > 1 ? "s" : ""}:`),
        el(
          "ul",
          {},
          shown.map((error) => {
            const label = error.field ? labelOfPath(error.field) : "Setup";
            const where = error.path && error.path !== error.field ? ` ${error.path.slice(error.field.length + 1)}` : "";
            // The label first; the JSON path after it, for scripts and the service's docs.
            const text = `${label}${where} (${error.path || "setup"}): ${error.message}`;
            return el(
              "li",
              {},
              error.field
                ? el("a", { href: `#${inputId(error.field)}`, onclick: (event) => { event.preventDefault(); state.errorSlots.get(error.field).input.focus(); } }, text)
                : text,
            );
          }),
        ),
      );
    }
  }
  return unplaced;
}

/** Plausibility warnings (never blocking) beside their fields and counted above the form. */
export function showWarnings(state, warnings) {
  for (const { warning } of state.errorSlots.values()) {
    warning.hidden = true;
    warning.textContent = "";
    warning.closest(".field")?.classList.remove("implausible");
  }
  for (const item of warnings) {
    const path = slotPath(state, item.path);
    const entry = state.errorSlots.get(path);
    if (!entry) continue;
    entry.warning.textContent = entry.warning.textContent ? `${entry.warning.textContent}; ${item.message}` : item.message;
    entry.warning.hidden = false;
    entry.warning.closest(".field")?.classList.add("implausible");
  }
  const summary = document.getElementById("editor-warnings");
  if (summary) {
    clear(summary);
    summary.hidden = warnings.length === 0;
    if (warnings.length) {
      summary.append(
        el("strong", {}, `${warnings.length} value${warnings.length > 1 ? "s" : ""} no circuit car has (saving is still allowed):`),
        el("ul", {}, warnings.map((w) => el("li", {}, `${labelOfPath(slotPath(state, w.path)) || "Setup"}: ${w.message}`))),
      );
    }
  }
}

/**
 * #/edit/new[?from=ID[&revision=N]], #/edit/:id[?revision=n] — edit a setup and save a revision.
 * @param {HTMLElement} view
 * @param {string} id setup id or "new".
 * @param {URLSearchParams} query
 */
export async function renderEditor(view, id, query) {
  const isNew = id === "new";
  const [setups, tyres, openapi] = await Promise.all([
    api.all("/api/setups"),
    api.all("/api/tyres"),
    api.get("/openapi.json").catch(() => null),
  ]);
  let base;
  let detail = null;
  let source = null;
  const revisionParam = query.get("revision");
  if (!isNew) {
    detail = await api.get(`/api/setups/${id}`);
    base = revisionParam ? (await api.get(`/api/setups/${id}/revisions/${revisionParam}`)).setup : detail.latest.setup;
  } else {
    const from = query.get("from") ?? (setups[0] ? String(setups[0].id) : null);
    if (from) {
      const original = await api.get(`/api/setups/${from}`);
      const revision = revisionParam ? await api.get(`/api/setups/${from}/revisions/${revisionParam}`) : original.latest;
      base = structuredClone(revision.setup);
      base.name = `${base.name} (copy)`;
      source = { setup_id: Number(from), revision: revision.revision, name: original.name, record: original };
    } else base = { schema_version: 1, name: "" };
  }
  const editedRevision = !isNew && revisionParam ? Number(revisionParam) : detail?.revision;
  const validatePath = openapi?.paths?.["/api/setups/validate"] ? "/api/setups/validate" : null;
  const state = new EditorState(base);
  clear(view);
  navigation.leaveGuard = () => state.dirty();

  let timer = null;
  const validateSoon = () => {
    if (!validatePath) return;
    clearTimeout(timer);
    // Text that is not a number is shown at once; the service checks the rest.
    showErrors(state, []);
    timer = setTimeout(async () => {
      try {
        const checked = await api.post(validatePath, { setup: state.setup });
        showErrors(state, []);
        showWarnings(state, (checked.warnings ?? []).flatMap((w) => fieldErrorsOf(w)));
      } catch (error) {
        if (error instanceof ApiError && error.status === 422) showErrors(state, error.fieldErrors);
      }
    }, 350);
  };

  const form = el("form", { class: "editor", "data-testid": "setup-editor", novalidate: true });
  for (const group of FIELD_GROUPS) {
    const fieldset = el("fieldset", { class: group.wide ? "wide" : "" }, el("legend", {}, group.title));
    for (const field of group.fields) {
      let control;
      if (field.kind === "text" || field.kind === "textarea") control = textControl(state, field, validateSoon);
      else if (field.kind === "select") control = selectControl(state, field, validateSoon);
      else if (field.kind === "tyre") control = tyreControl(state, field, tyres, validateSoon);
      else if (field.kind === "differential") control = differentialControl(state, field, validateSoon);
      else control = numberInput(state, field.path, field.unit, { nullable: field.nullable, onchange: validateSoon });
      fieldset.append(fieldRow(state, field, control));
    }
    form.append(fieldset);
  }

  // A new setup is filed on creation; an existing one is filed on its page (no revision).
  const record = isNew
    ? Object.fromEntries(
        [
          ["car", "Car"],
          ["event", "Event"],
          ["session", "Session"],
          ["tags", "Tags (comma separated)"],
        ].map(([key, label]) => {
          const initial = source?.record ? (key === "tags" ? (source.record.tags ?? []).join(", ") : source.record[key] ?? "") : "";
          return [key, { label, input: el("input", { type: "text", id: `new-${key}`, value: initial, size: key === "tags" ? 22 : 12, maxlength: 200 }) }];
        }),
      )
    : null;
  const author = el("input", { type: "text", id: "save-author", value: localStorage.getItem("cornerlab.author") ?? "" });
  const note = el("input", { type: "text", id: "save-note", placeholder: "what changed and why", size: 50 });
  const save = el("button", { type: "submit", class: "primary", id: "save-setup" }, isNew ? "Create setup" : "Save new revision");
  const templatePicker = isNew && setups.length
    ? el(
        "label",
        { class: "inline" },
        "Start from ",
        el(
          "select",
          {
            id: "template",
            onchange: (event) => {
              location.hash = `#/edit/new?from=${event.target.value}`;
            },
          },
          setups.map((s) => el("option", { value: s.id, selected: String(s.id) === (query.get("from") ?? String(setups[0].id)) }, s.name)),
        ),
      )
    : null;

  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    if (state.typing.size) {
      showErrors(state, []);
      setStatus("Some fields are not numbers: see the messages next to them", "error");
      return;
    }
    save.disabled = true;
    localStorage.setItem("cornerlab.author", author.value);
    const body = { setup: state.setup, author: author.value || null, note: note.value };
    if (isNew) {
      for (const key of ["car", "event", "session"]) body[key] = record[key].input.value.trim();
      body.tags = record.tags.input.value.split(/[,;]/).map((t) => t.trim()).filter(Boolean);
      if (source) body.source = { setup_id: source.setup_id, revision: source.revision };
    } else if (editedRevision !== detail.revision) body.based_on_revision = editedRevision;
    try {
      const saved = isNew ? await api.post("/api/setups", body) : await api.post(`/api/setups/${id}/revisions`, body);
      showErrors(state, []);
      const setupId = saved.id ?? saved.setup_id ?? id;
      setStatus(`Saved ${state.setup.name} r${saved.revision}`);
      navigation.leaveGuard = null;
      location.hash = `#/setups/${setupId}`;
    } catch (error) {
      if (error instanceof ApiError && (error.status === 422 || error.status === 400)) {
        showErrors(state, error.fieldErrors);
        setStatus("The service rejected the setup: see the messages next to the fields", "error");
      } else {
        setStatus(String(error.message ?? error), "error");
      }
    } finally {
      save.disabled = false;
    }
  });

  const saveBar = el(
    "div",
    { class: "savebar" },
    record ? Object.values(record).map(({ label, input }) => el("label", { class: "inline", for: input.id }, `${label} `, input)) : null,
    el("label", { for: author.id }, "Author "),
    author,
    el("label", { for: note.id }, " Revision note "),
    note,
    " ",
    save,
  );
  form.prepend(
    el("div", { id: "editor-errors", class: "errors", role: "alert", hidden: true }),
    el("div", { id: "editor-warnings", class: "warnings", "data-testid": "editor-warnings", hidden: true }),
  );
  form.append(saveBar);
  const title = isNew
    ? source
      ? `New setup (a copy of ${source.name} r${source.revision})`
      : "New setup"
    : editedRevision !== detail.revision
      ? `Edit ${detail.name} from r${editedRevision} (saves r${detail.revision + 1}, after r${detail.revision})`
      : `Edit ${detail.name} (new revision r${detail.revision + 1} on r${detail.revision})`;
  view.append(
    el(
      "section",
      { class: "panel" },
      el("div", { class: "panel-head" }, el("h2", { "data-testid": "editor-title" }, title), el("div", { class: "toolbar" }, templatePicker)),
      el("p", { class: "muted" }, "Engineering units on screen (a decimal comma is fine); the service stores SI. Fields not shown here (kinematic tables, aero map) are kept as they are."),
      form,
    ),
  );
  validateSoon();
}

/** A plausibility warning `{loc, msg}` as the editor's `{path, message}`. */
function fieldErrorsOf(warning) {
  const loc = (warning.loc ?? []).map(String);
  while (loc.length && (loc[0] === "body" || loc[0] === "setup")) loc.shift();
  return [{ path: loc.join("."), message: warning.msg }];
}
