// DOM helpers. User-provided text (names, notes, tags, authors) only ever reaches the page as
// text nodes: there is deliberately no way to pass HTML through these helpers.

/**
 * Create an element.
 * @param {string} tag
 * @param {Object} [attrs] attributes; `class`, `text`, `dataset`, `on<event>` are special.
 * @param {...(Node|string|number|null|undefined|Array)} children strings become text nodes.
 * @returns {HTMLElement}
 */
export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs || {})) {
    if (value === undefined || value === null || value === false) continue;
    if (key === "class") node.className = value;
    else if (key === "text") node.textContent = String(value);
    else if (key === "dataset") Object.assign(node.dataset, value);
    else if (key.startsWith("on") && typeof value === "function") {
      node.addEventListener(key.slice(2), value);
    } else if (key === "value") node.value = value;
    else if (key === "checked" || key === "disabled" || key === "selected") node[key] = Boolean(value);
    else node.setAttribute(key, value === true ? "" : String(value));
  }
  append(node, children);
  return node;
}

/** Append children (strings as text nodes, arrays flattened, null skipped). */
export function append(node, children) {
  for (const child of children.flat(Infinity)) {
    if (child === null || child === undefined || child === false) continue;
    node.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return node;
}

/**
 * Text for plotly labels, names and templates: plotly renders a small HTML subset there, so user
 * text (setup names) is written as character references and stays text.
 */
export function escapeForPlotly(text) {
  return String(text).replace(/[&<>"']/g, (c) => `&#${c.charCodeAt(0)};`);
}

/** Remove every child of a node. */
export function clear(node) {
  while (node.firstChild) node.removeChild(node.firstChild);
  return node;
}

/** A table from column headers and rows of cells (strings or nodes). */
export function table(headers, rows, attrs = {}) {
  return el(
    "table",
    attrs,
    el("thead", {}, el("tr", {}, headers.map((h) => el("th", { scope: "col" }, h)))),
    el(
      "tbody",
      {},
      rows.map((row) =>
        row instanceof HTMLElement ? row : el("tr", {}, row.map((cell) => el("td", {}, cell))),
      ),
    ),
  );
}

/** Format an ISO timestamp for the library (local time, minutes). */
export function formatTime(iso) {
  if (!iso) return "";
  const date = new Date(iso);
  if (Number.isNaN(date.getTime())) return String(iso);
  return date.toLocaleString(undefined, {
    year: "numeric",
    month: "short",
    day: "2-digit",
    hour: "2-digit",
    minute: "2-digit",
  });
}

/** Show a transient message in the header status line (text only). */
export function setStatus(message, kind = "info") {
  const status = document.getElementById("status");
  if (!status) return;
  status.textContent = message;
  status.dataset.kind = kind;
}

/** Trigger a browser download of a text blob. */
export function downloadText(filename, text, mime = "text/csv") {
  const blob = new Blob([text], { type: mime });
  const url = URL.createObjectURL(blob);
  const link = el("a", { href: url, download: filename });
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

/**
 * What stops the router from leaving the page: a view with unsaved work sets `leaveGuard` to a
 * function that answers true while there is something to lose (the editor does).
 */
export const navigation = { leaveGuard: null };
