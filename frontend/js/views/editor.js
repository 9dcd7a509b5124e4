// Setup editor: grouped fields in engineering units, stored as SI; the service's 422 detail is
// shown next to the field it names; tyre files are uploaded to the tyre library.

import { ApiError, api } from "../api.js";
import { clear, el, setStatus } from "../dom.js";
import {
  DIFFERENTIAL_TYPES,
  FIELD_GROUPS,
  TYRE_MODEL_FIELDS,
  deletePath,
  getPath,
  setPath,
} from "../setup-fields.js";
import { fromDisplay, toDisplay } from "../units.js";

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
    this.errorSlots = new Map(); // path -> {slot, input}
  }
}

function numberInput(state, path, unit, { nullable = false, onchange } = {}) {
  const current = getPath(state.setup, path);
  const shown = typeof current === "number" ? toDisplay(current, unit) : "";
  const input = el("input", {
    type: "number",
    step: "any",
    id: inputId(path),
    name: path,
    value: shown === null ? "" : String(shown),
    "data-path": path,
    inputmode: "decimal",
  });
  input.dataset.initial = input.value;
  input.addEventListener("input", () => {
    if (input.value === input.dataset.initial) {
      // Unchanged text: keep the original SI value bit for bit.
      if (current !== undefined) setPath(state.setup, path, current);
    } else if (input.value.trim() === "") {
      if (nullable) setPath(state.setup, path, null);
      else deletePath(state.setup, path);
    } else if (Number.isFinite(input.valueAsNumber)) {
      setPath(state.setup, path, fromDisplay(input.valueAsNumber, unit));
    }
    onchange?.();
  });
  return input;
}

function fieldRow(state, field, control) {
  const errorSlot = el("p", { class: "field-error", id: `${inputId(field.path)}-error`, role: "alert", hidden: true });
  state.errorSlots.set(field.path, { slot: errorSlot, input: control });
  control.setAttribute("aria-describedby", errorSlot.id);
  const unit = field.unit ? el("span", { class: "unit" }, field.unit) : null;
  return el(
    "div",
    { class: "field", "data-field": field.path },
    el("label", { for: control.id }, field.label),
    el("div", { class: "control" }, control, unit),
    errorSlot,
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

/** Clear all messages, then show each error next to the field it names (longest path prefix). */
export function showErrors(state, errors) {
  for (const { slot, input } of state.errorSlots.values()) {
    slot.hidden = true;
    slot.textContent = "";
    input.removeAttribute("aria-invalid");
    slot.closest(".field")?.classList.remove("invalid");
  }
  const unplaced = [];
  for (const error of errors) {
    let path = error.path;
    while (path && !state.errorSlots.has(path)) path = path.includes(".") ? path.slice(0, path.lastIndexOf(".")) : "";
    const entry = state.errorSlots.get(path);
    if (!entry) {
      unplaced.push(error);
      continue;
    }
    const detail = error.path !== path ? `${error.path.slice(path.length + 1)}: ${error.message}` : error.message;
    entry.slot.textContent = entry.slot.textContent ? `${entry.slot.textContent}; ${detail}` : detail;
    entry.slot.hidden = false;
    entry.input.setAttribute("aria-invalid", "true");
    entry.slot.closest(".field")?.classList.add("invalid");
  }
  const summary = document.getElementById("editor-errors");
  if (summary) {
    clear(summary);
    summary.hidden = errors.length === 0;
    if (errors.length) {
      summary.append(
        el("strong", {}, `${errors.length} problem${errors.length > 1 ? "s" : ""}:`),
        el(
          "ul",
          {},
          errors.map((error) => {
            const target = [...state.errorSlots.keys()].find((p) => error.path === p || error.path.startsWith(`${p}.`));
            const text = `${error.path || "setup"}: ${error.message}`;
            return el(
              "li",
              {},
              target
                ? el("a", { href: `#${inputId(target)}`, onclick: (event) => { event.preventDefault(); state.errorSlots.get(target).input.focus(); } }, text)
                : text,
            );
          }),
        ),
      );
    }
  }
  return unplaced;
}

/**
 * #/edit/new[?from=ID], #/edit/:id[?revision=n] — edit a setup and save a revision.
 * @param {HTMLElement} view
 * @param {string} id setup id or "new".
 * @param {URLSearchParams} query
 */
export async function renderEditor(view, id, query) {
  const isNew = id === "new";
  const [listing, tyres, openapi] = await Promise.all([
    api.get("/api/setups"),
    api.get("/api/tyres").then((r) => r.data ?? r),
    api.get("/openapi.json").catch(() => null),
  ]);
  const setups = listing.data ?? listing;
  let base;
  let detail = null;
  if (!isNew) {
    detail = await api.get(`/api/setups/${id}`);
    const revision = query.get("revision");
    base = revision ? (await api.get(`/api/setups/${id}/revisions/${revision}`)).setup : detail.latest.setup;
  } else {
    const from = query.get("from") ?? (setups[0] ? String(setups[0].id) : null);
    base = from ? structuredClone((await api.get(`/api/setups/${from}`)).latest.setup) : { schema_version: 1, name: "" };
    if (from) base.name = `${base.name} (copy)`;
  }
  const validatePath = openapi?.paths?.["/api/setups/validate"] ? "/api/setups/validate" : null;
  const state = new EditorState(base);
  clear(view);

  let timer = null;
  const validateSoon = () => {
    if (!validatePath) return;
    clearTimeout(timer);
    timer = setTimeout(async () => {
      try {
        await api.post(validatePath, { setup: state.setup });
        showErrors(state, []);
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
    save.disabled = true;
    localStorage.setItem("cornerlab.author", author.value);
    const body = { setup: state.setup, author: author.value || null, note: note.value };
    try {
      const saved = isNew ? await api.post("/api/setups", body) : await api.post(`/api/setups/${id}/revisions`, body);
      showErrors(state, []);
      const setupId = saved.id ?? saved.setup_id ?? id;
      setStatus(`Saved ${state.setup.name} r${saved.revision}`);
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
    el("label", { for: author.id }, "Author "),
    author,
    el("label", { for: note.id }, " Revision note "),
    note,
    " ",
    save,
  );
  form.prepend(el("div", { id: "editor-errors", class: "errors", role: "alert", hidden: true }));
  form.append(saveBar);
  view.append(
    el(
      "section",
      { class: "panel" },
      el(
        "div",
        { class: "panel-head" },
        el("h2", {}, isNew ? "New setup" : `Edit ${detail.name} (new revision on r${detail.revision})`),
        el("div", { class: "toolbar" }, templatePicker),
      ),
      el("p", { class: "muted" }, "Engineering units on screen; the service stores SI. Fields not shown here (kinematic tables, aero map) are kept as they are."),
      form,
    ),
  );
}
