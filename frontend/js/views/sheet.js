// Read-only setup sheets: one per revision, grouped as the editor, with the derived values an
// engineer checks first (from `GET /api/setups/{id}/revisions/{n}/sheet`); printable, one page
// per setup.

import { api } from "../api.js";
import { clear, el, formatTime, table } from "../dom.js";
import { FIELD_GROUPS, getPath } from "../setup-fields.js";
import { fmt, toDisplay } from "../units.js";

// Fields that engineers read as percentages (stored as shares 0..1).
const SHARE_FIELDS = new Set(["aero.balance_front", "brakes.front_share", "powertrain.awd_front_share"]);

const percent = (share) => (typeof share === "number" ? `${fmt(100 * share, 4)} %` : "–");
const value = (number, unit, digits = 4) => (typeof number === "number" ? `${fmt(toDisplay(number, unit), digits)}${unit ? ` ${unit}` : ""}` : "–");

function derivedRows(derived) {
  const f = derived.front;
  const r = derived.rear;
  const pair = (pick, unit, digits) => `${value(pick(f), unit, digits)} / ${value(pick(r), unit, digits)}`;
  return [
    ["Wheel rate front / rear", pair((a) => a.wheel_rate_N_per_m, "N/mm")],
    ["Ride rate (with tyre) front / rear", pair((a) => a.ride_rate_N_per_m, "N/mm")],
    ["Ride frequency front / rear", pair((a) => a.ride_frequency_Hz, "Hz", 3)],
    ["Roll stiffness, springs front / rear", pair((a) => a.spring_roll_stiffness_Nm_per_deg, "N·m/deg")],
    ["Roll stiffness, springs + bar front / rear", pair((a) => a.roll_stiffness_Nm_per_deg, "N·m/deg")],
    [
      "Roll stiffness with the chassis front / rear",
      `${value(derived.effective_roll_stiffness_front_Nm_per_deg, "N·m/deg")} / ${value(derived.effective_roll_stiffness_rear_Nm_per_deg, "N·m/deg")}`,
    ],
    ["Roll stiffness distribution (front)", percent(derived.roll_stiffness_front_share)],
    ["LLTD, closed form (front share)", percent(derived.lltd_front)],
    ["Roll gradient, closed form", value(derived.roll_gradient_deg_per_g, "deg/g", 3)],
    ["Static weight distribution front / rear", `${percent(derived.front_weight_share)} / ${percent(1 - derived.front_weight_share)}`],
    ["Static axle loads front / rear", pair((a) => a.static_load_N, "N", 5)],
    ["Cross weight (FL + RR)", percent(derived.cross_weight_share)],
    ["Aero balance (front share of downforce)", percent(derived.aero_balance_front)],
    ["Lift / drag (C_L·A / C_D·A)", fmt(derived.lift_to_drag, 3)],
    ["Sprung mass", value(derived.sprung_mass_kg, "kg", 5)],
    ["Sprung CG height", value(derived.sprung_cg_height_m, "mm")],
    ["Sprung CG above the roll axis", value(derived.roll_axis_to_sprung_cg_m, "mm")],
    ["Dynamic index I_z / (m·a·b)", fmt(derived.yaw_inertia_ratio, 3)],
  ];
}

function enteredValue(setup, field, tyreNames) {
  const raw = getPath(setup, field.path);
  if (field.kind === "tyre") {
    if (!raw) return "–";
    if (raw.model === "mf") {
      const file = raw.tir_sha256 ? `${tyreNames.get(raw.tir_sha256) ?? "tyre file"} (${raw.tir_sha256.slice(0, 8)})` : raw.tir_file ?? "?";
      const scaling = raw.scaling ? `, scaling ${Object.entries(raw.scaling).map(([k, v]) => `${k} ${v}`).join(" ")}` : "";
      return `MF ${file}${scaling}`;
    }
    return `${raw.model}: ${Object.entries(raw).filter(([k]) => k !== "model").map(([k, v]) => `${k} ${v}`).join(", ")}`;
  }
  if (field.kind === "differential") {
    if (!raw) return "none (undriven)";
    return raw.type === "lsd" ? `LSD, preload ${fmt(raw.preload_Nm)} N·m, ramp ${fmt(raw.ramp_coefficient)}` : raw.type;
  }
  if (raw === undefined || raw === null) return field.nullable ? "rigid" : "–";
  if (typeof raw !== "number") return String(raw);
  if (SHARE_FIELDS.has(field.path)) return percent(raw);
  return value(raw, field.unit ?? "", 6);
}

function sheet(data, summary, tyreNames) {
  const setup = data.setup;
  const record = [summary.car, summary.event, summary.session].filter(Boolean).join(" · ");
  const groups = FIELD_GROUPS.filter((group) => group.title !== "Setup").map((group) =>
    el(
      "div",
      { class: "sheet-group" },
      el("h4", {}, group.title),
      table(
        ["Field", "Value"],
        // Shares are shown in percent: the editor's "(0..1)" hint does not apply here.
        group.fields.map((field) => [field.label.replace(" (0..1)", ""), enteredValue(setup, field, tyreNames)]),
        { class: "grid compact" },
      ),
    ),
  );
  return el(
    "section",
    { class: "panel sheet", "data-testid": `sheet-${data.setup_id}-r${data.revision}` },
    el("h2", {}, `Setup sheet — ${data.name} r${data.revision}`),
    el(
      "p",
      { class: "muted" },
      record ? `${record}. ` : "",
      `Setup ${data.setup_id}, revision ${data.revision} of ${summary.revision}, by ${data.author ?? summary.latest_author ?? ""} ${formatTime(data.created_at)}. `,
      setup.notes ?? "",
    ),
    data.warnings.length
      ? el("div", { class: "warning", "data-testid": "sheet-warnings" }, el("strong", {}, "Plausibility: "), el("ul", {}, data.warnings.map((w) => el("li", {}, w.msg))))
      : null,
    el("h3", {}, "Derived values"),
    table(["Quantity", "Value"], derivedRows(data.derived), { class: "grid compact derived", "data-testid": "sheet-derived" }),
    el("h3", {}, "Setup"),
    el("div", { class: "sheet-groups" }, groups),
  );
}

/** #/sheets?revisions=SETUP:REV,SETUP:REV */
export async function renderSheets(view, query) {
  const pairs = (query.get("revisions") ?? "")
    .split(",")
    .map((item) => item.split(":").map(Number))
    .filter(([setupId, revision]) => setupId > 0 && revision > 0);
  if (!pairs.length) {
    clear(view).append(el("p", {}, "No revisions named: open a sheet from a setup or a comparison."));
    return;
  }
  const [tyres, ...loaded] = await Promise.all([
    api.all("/api/tyres"),
    ...pairs.map(async ([setupId, revision]) => {
      const [data, summary, meta] = await Promise.all([
        api.get(`/api/setups/${setupId}/revisions/${revision}/sheet`),
        api.get(`/api/setups/${setupId}`),
        api.get(`/api/setups/${setupId}/revisions/${revision}`),
      ]);
      return { data: { ...data, author: meta.author, created_at: meta.created_at }, summary };
    }),
  ]);
  const tyreNames = new Map(tyres.map((t) => [t.sha256, t.filename]));
  clear(view).append(
    el(
      "div",
      { class: "toolbar no-print" },
      el("button", { type: "button", class: "primary", onclick: () => window.print() }, "Print"),
      el("span", { class: "muted" }, `${loaded.length} setup sheet${loaded.length > 1 ? "s" : ""}, one page each when printed.`),
    ),
    ...loaded.map(({ data, summary }) => sheet(data, summary, tyreNames)),
  );
}
