// Hash router of the dashboard. Each view renders into <main>; errors are shown as text.

import { ApiError } from "./api.js";
import { clear, el, navigation, setStatus } from "./dom.js";
import { renderCompare } from "./views/compare.js";
import { renderEditor } from "./views/editor.js";
import { renderLibrary, renderSetup } from "./views/library.js";
import { renderResult } from "./views/result.js";
import { renderResults } from "./views/run.js";
import { renderSheets } from "./views/sheet.js";
import { renderToken } from "./views/token.js";

const ROUTES = [
  [/^\/?$/, (view, query) => renderLibrary(view, query)],
  [/^\/setups$/, (view, query) => renderLibrary(view, query)],
  [/^\/setups\/(\d+)$/, (view, query, id) => renderSetup(view, id)],
  [/^\/edit\/(new|\d+)$/, (view, query, id) => renderEditor(view, id, query)],
  [/^\/results$/, (view) => renderResults(view)],
  [/^\/results\/(\d+)$/, (view, query, id) => renderResult(view, id)],
  [/^\/compare$/, (view, query) => renderCompare(view, query)],
  [/^\/sheets$/, (view, query) => renderSheets(view, query)],
  [/^\/token$/, (view) => renderToken(view)],
];

let generation = 0;

async function route() {
  const view = document.getElementById("view");
  const hash = location.hash.replace(/^#/, "");
  const [path, search = ""] = hash.split("?");
  const query = new URLSearchParams(search);
  const current = ++generation;
  for (const link of document.querySelectorAll("nav a")) {
    const section = link.getAttribute("href").replace(/^#/, "");
    const active = section === "/setups" ? path === "" || path === "/" || path.startsWith("/setups") : path.startsWith(section);
    if (active) link.setAttribute("aria-current", "page");
    else link.removeAttribute("aria-current");
  }
  const match = ROUTES.map(([pattern, render]) => [path.match(pattern), render]).find(([m]) => m);
  clear(view).append(el("p", { class: "muted" }, "Loading…"));
  if (!match) {
    clear(view).append(el("p", {}, `No page at ${hash}. `, el("a", { href: "#/setups" }, "Back to the library")));
    return;
  }
  const [groups, render] = match;
  // Each visit renders into its own container, attached only if it is still the latest visit:
  // a slow page never overwrites the one the user went on to.
  const container = el("div", { class: "route" });
  try {
    await render(container, query, ...groups.slice(1));
    if (current !== generation) return;
    clear(view).append(container);
    view.dataset.route = path || "/";
  } catch (error) {
    if (current !== generation) return;
    const message = error instanceof ApiError ? error.message : String(error?.message ?? error);
    clear(view).append(el("section", { class: "panel" }, el("h2", {}, "Something went wrong"), el("p", { class: "error" }, message)));
    setStatus(message, "error");
  }
}

// The skip link focuses <main> instead of navigating (the hash is the router's).
document.querySelector(".skip")?.addEventListener("click", (event) => {
  event.preventDefault();
  document.getElementById("view").focus();
});
// Leaving a page with unsaved changes asks first; "stay" puts the address back.
let currentHash = location.hash;
let restoring = false;
const dirty = () => Boolean(navigation.leaveGuard?.());
window.addEventListener("hashchange", () => {
  if (restoring) {
    restoring = false;
    return;
  }
  if (dirty() && !window.confirm("This setup has unsaved changes. Leave the editor and lose them?")) {
    restoring = true;
    location.hash = currentHash;
    return;
  }
  navigation.leaveGuard = null;
  currentHash = location.hash;
  route();
});
window.addEventListener("beforeunload", (event) => {
  if (!dirty()) return;
  event.preventDefault();
  event.returnValue = "";
});
route();
