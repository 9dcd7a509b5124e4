// The team member's API token (SPEC §7): once the service has tokens, every write needs
// `Authorization: Bearer <token>` and is recorded under the token's name.

import { api } from "../api.js";
import { clear, el, setStatus } from "../dom.js";

export const TOKEN_KEY = "cornerlab.token";

/** #/token */
export async function renderToken(view) {
  const health = await api.get("/api/health");
  const stored = localStorage.getItem(TOKEN_KEY);
  const input = el("input", { type: "password", id: "api-token", size: 60, autocomplete: "off", value: stored ?? "" });
  const save = el("button", { type: "submit", class: "primary", id: "save-token" }, "Use this token");
  const forget = el(
    "button",
    {
      type: "button",
      id: "forget-token",
      onclick: () => {
        localStorage.removeItem(TOKEN_KEY);
        setStatus("API token forgotten");
        renderToken(view);
      },
    },
    "Forget token",
  );
  const form = el(
    "form",
    { class: "panel", "data-testid": "token-form" },
    el("h2", {}, "API token"),
    el(
      "p",
      { "data-testid": "auth-state" },
      health.auth
        ? "This service has API tokens: saving setups, uploading tyres and starting jobs need yours. Your writes are recorded under its name."
        : "This service has no API tokens yet: writes are open (loopback only) and recorded under the author you type.",
    ),
    el("p", { class: "muted" }, "A token is created on the server with `cornerlab token create --name NAME`. It is kept in this browser only."),
    el("div", { class: "toolbar" }, el("label", { for: input.id }, "Token "), input, save, stored ? forget : null),
    el("p", { class: "muted" }, stored ? "A token is stored in this browser." : "No token stored in this browser."),
  );
  form.addEventListener("submit", (event) => {
    event.preventDefault();
    const token = input.value.trim();
    if (token) localStorage.setItem(TOKEN_KEY, token);
    else localStorage.removeItem(TOKEN_KEY);
    setStatus(token ? "API token stored" : "API token forgotten");
    renderToken(view);
  });
  clear(view).append(form);
}
