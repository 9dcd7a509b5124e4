// A plot with its export toolbar: a PNG that says what it shows, and a CSV of the plotted data
// with a metadata header.

import { downloadText, el, escapeForPlotly } from "./dom.js";

const PLOT_CONFIG = { responsive: true, displaylogo: false, toImageButtonOptions: { format: "png" } };

/** `ay [g]` -> `ay_g`, `C_N = N / (m·g·L) [-]` -> `C_N`: one naming style (SI-suffix names). */
export function columnName(title) {
  const text = String(title ?? "").replace(/<[^>]*>/g, "");
  const match = text.match(/^\s*([^[=]+?)\s*(?:=[^[]*)?(?:\[([^\]]*)\])?\s*$/);
  const stem = (match?.[1] ?? text).trim().replace(/[^\p{L}\p{N}]+/gu, "_").replace(/^_+|_+$/g, "");
  const unit = (match?.[2] ?? "").trim();
  const suffix = { g: "g", "N·m": "Nm", "km/h": "kph", deg: "deg", mm: "mm", N: "N", "1/s": "per_s", m: "m" }[unit];
  return suffix ? `${stem}_${suffix}` : stem;
}

function axisTitle(layout, axis) {
  const title = layout?.[axis]?.title;
  if (!title) return axis.replace("axis", "");
  return typeof title === "string" ? title : title.text ?? axis;
}

/** HTML character references written for plotly (`&#60;`) back to the text they stand for. */
export function unescapeEntities(text) {
  return String(text)
    .replace(/&#(\d+);/g, (_, code) => String.fromCodePoint(Number(code)))
    .replace(/&lt;/g, "<")
    .replace(/&gt;/g, ">")
    .replace(/&quot;/g, '"')
    .replace(/&amp;/g, "&");
}

/**
 * One CSV cell. Text that a spreadsheet would run as a formula (leading `=`, `+`, `-`, `@`, tab
 * or carriage return) gets a leading apostrophe (OWASP's CSV-injection advice); numbers are
 * written as numbers.
 */
export function csvCell(value) {
  if (value === null || value === undefined) return "";
  if (typeof value === "number") return Number.isFinite(value) ? String(value) : "";
  let text = String(value);
  if (/^[=+\-@\t\r]/.test(text)) text = `'${text}`;
  return /[",\n\r]/.test(text) ? `"${text.replaceAll('"', '""')}"` : text;
}

/**
 * The plotted data as CSV: `# key: value` metadata lines, a header of SI-suffix names, then
 * one row per plotted point with the name of its trace. Rows repeated exactly (a closed loop's
 * first point) are written once; traces marked `meta.csv === false` (the same points drawn
 * again along another family of lines) are left out. `meta.columns` name a trace's
 * `customdata` columns, which are appended.
 * @param {Object[]} data plotly traces.
 * @param {Object} layout plotly layout; `layout.meta.csv` may name the axis columns.
 * @param {Object<string, string>} [metadata] header lines, in order.
 */
export function figureToCsv(data, layout, metadata = {}) {
  const scene = layout?.scene ?? {};
  const named = layout?.meta?.csv ?? {};
  const is3d = data.some((trace) => trace.type === "surface" || trace.type === "scatter3d");
  const axes = is3d
    ? [named.x ?? columnName(axisTitle(scene, "xaxis")), named.y ?? columnName(axisTitle(scene, "yaxis")), named.z ?? columnName(axisTitle(scene, "zaxis"))]
    : [named.x ?? columnName(axisTitle(layout, "xaxis")), named.y ?? columnName(axisTitle(layout, "yaxis"))];
  const extra = [...new Set(data.filter((t) => t.meta?.csv !== false).flatMap((trace) => trace.meta?.columns ?? []))].filter((c) => !axes.includes(c));
  const lines = Object.entries(metadata)
    .filter(([, value]) => value !== undefined && value !== null && value !== "")
    .map(([key, value]) => `# ${key}: ${unescapeEntities(value).replace(/[\r\n]+/g, " ")}`);
  lines.push(["trace", ...axes, ...extra].map(csvCell).join(","));
  const seen = new Set();
  const push = (cells) => {
    const line = cells.map(csvCell).join(",");
    if (seen.has(line)) return;
    seen.add(line);
    lines.push(line);
  };
  for (const trace of data) {
    if (trace.meta?.csv === false) continue;
    const name = unescapeEntities(trace.meta?.label ?? trace.name ?? trace.type ?? "");
    if (trace.type === "surface") {
      trace.z.forEach((row, i) =>
        row.forEach((z, j) => {
          const x = Array.isArray(trace.x?.[0]) ? trace.x[i][j] : trace.x?.[j];
          const y = Array.isArray(trace.y?.[0]) ? trace.y[i][j] : trace.y?.[i];
          push([name, x, y, z]);
        }),
      );
      continue;
    }
    const xs = trace.x ?? [];
    const columns = trace.meta?.columns ?? [];
    xs.forEach((x, i) => {
      if (x === null && (trace.y?.[i] ?? null) === null) return; // gap markers between segments
      const cells = is3d ? [name, x, trace.y?.[i], trace.z?.[i]] : [name, x, trace.y?.[i]];
      const custom = trace.customdata?.[i];
      const customCells = extra.map((column) => {
        const index = columns.indexOf(column);
        return index >= 0 && Array.isArray(custom) ? custom[index] : "";
      });
      push([...cells, ...customCells]);
    });
  }
  return `${lines.join("\n")}\n`;
}

/**
 * Rows as CSV with the same metadata header and cells as `figureToCsv`, for plots whose data
 * are not points along x (parallel coordinates, a scatter matrix, a contour of samples).
 * @param {string[]} columns header (SI-suffix names).
 * @param {Array[]} rows cells.
 */
export function tableToCsv(columns, rows, metadata = {}) {
  const lines = Object.entries(metadata)
    .filter(([, value]) => value !== undefined && value !== null && value !== "")
    .map(([key, value]) => `# ${key}: ${unescapeEntities(value).replace(/[\r\n]+/g, " ")}`);
  lines.push(columns.map(csvCell).join(","));
  for (const row of rows) lines.push(row.map(csvCell).join(","));
  return `${lines.join("\n")}\n`;
}

/** What an export says about itself: title, setup(s), conditions, solver, date. */
function describeExport(title, context = {}) {
  return {
    plot: title,
    setup: context.setup,
    conditions: context.conditions,
    "solver version": context.solver,
    source: context.source,
    exported: new Date().toISOString().replace(/\.\d+Z$/, "Z"),
  };
}

/** The PNG's title block: the plot's title, then setup, conditions and date in small type. */
export function exportTitle(title, context = {}) {
  const about = describeExport(title, context);
  const small = [about.setup, about.conditions, about["solver version"] ? `solver ${about["solver version"]}` : null, `exported ${about.exported}`]
    .filter(Boolean)
    .map((text) => escapeForPlotly(unescapeEntities(text)));
  return `${escapeForPlotly(unescapeEntities(title))}<br><span style="font-size:12px">${small.join(" · ")}</span>`;
}

async function exportPng(plot, filename, title, context, height) {
  const layout = JSON.parse(JSON.stringify(plot.layout ?? {}));
  layout.title = { text: exportTitle(title, context), x: 0.01, xanchor: "left", font: { size: 18 } };
  layout.margin = { ...(layout.margin ?? {}), t: 96 };
  plot.dataset.exportTitle = layout.title.text;
  const url = await window.Plotly.toImage({ data: plot.data, layout }, { format: "png", width: 1400, height: height + 70 });
  const link = el("a", { href: url, download: `${filename}.png` });
  document.body.append(link);
  link.click();
  link.remove();
}

/**
 * A titled panel holding a plotly figure and its PNG/CSV export buttons.
 * @param {string} title visible heading (text).
 * @param {{data: Object[], layout: Object}} figure
 * @param {string} name base name of the exported files (sanitised).
 * @param {Object} [options] `height` in px, `testid` for tests, `context` ({setup, conditions,
 *   solver, source}: what the exports say about themselves), `tools` (nodes for the toolbar),
 *   `csv` (a function giving `{columns, rows}` to export instead of the plotted points).
 * @returns {HTMLElement} the panel; the plot is drawn once it is attached.
 */
export function plotPanel(title, figure, name, options = {}) {
  // Setup names are user text: keep file names to letters, digits, dot, dash, underscore.
  const filename = String(name).replace(/[^\p{L}\p{N}._-]+/gu, "_").replace(/^_+|_+$/g, "") || "plot";
  const height = options.height ?? 520;
  const plot = el("div", { class: "plot", "data-testid": options.testid ?? "plot", role: "img", "aria-label": title });
  plot.style.height = `${height}px`;
  const pngButton = el("button", { type: "button", onclick: () => exportPng(plot, filename, title, options.context, height) }, "Export PNG");
  const csvButton = el("button", {
    type: "button",
    onclick: () => {
      const about = describeExport(title, options.context);
      const text = options.csv
        ? (({ columns, rows }) => tableToCsv(columns, rows, about))(options.csv())
        : figureToCsv(plot.data ?? figure.data, plot.layout ?? figure.layout, about);
      downloadText(`${filename}.csv`, text);
    },
  }, "Export CSV");
  const panel = el(
    "section",
    { class: "panel plot-panel" },
    el("div", { class: "panel-head" }, el("h3", {}, title), el("div", { class: "toolbar" }, options.tools ?? null, pngButton, csvButton)),
    plot,
  );
  const layout = { margin: { l: 70, r: 20, t: 30, b: 60 }, ...figure.layout };
  // Draw once the panel is in the document so plotly can measure the container.
  let frames = 0;
  const draw = () => {
    if (!plot.isConnected) {
      // A panel built for a view the user already left is never attached: stop after ~5 s.
      if (frames++ < 300) requestAnimationFrame(draw);
      return;
    }
    window.Plotly.newPlot(plot, figure.data, layout, PLOT_CONFIG).then(() => {
      plot.dataset.ready = "true";
      options.onDrawn?.(plot);
    });
  };
  queueMicrotask(draw);
  return panel;
}
