// A plot with its export toolbar: PNG through plotly, CSV of the plotted data.

import { downloadText, el } from "./dom.js";

const PLOT_CONFIG = { responsive: true, displaylogo: false, toImageButtonOptions: { format: "png" } };

function axisTitle(layout, axis) {
  const title = layout?.[axis]?.title;
  if (!title) return axis.replace("axis", "");
  return typeof title === "string" ? title : title.text ?? axis;
}

function csvCell(value) {
  if (value === null || value === undefined) return "";
  const text = String(value);
  return /[",\n]/.test(text) ? `"${text.replaceAll('"', '""')}"` : text;
}

/**
 * The plotted data as CSV: one row per point, `trace` naming its line.
 *
 * Traces may carry `meta.columns` naming their `customdata` columns, which are appended.
 */
export function figureToCsv(data, layout) {
  const scene = layout?.scene ?? {};
  const is3d = data.some((trace) => trace.type === "surface" || trace.type === "scatter3d");
  const headers = is3d
    ? ["trace", axisTitle(scene, "xaxis"), axisTitle(scene, "yaxis"), axisTitle(scene, "zaxis")]
    : ["trace", axisTitle(layout, "xaxis"), axisTitle(layout, "yaxis")];
  const extra = [...new Set(data.flatMap((trace) => trace.meta?.columns ?? []))];
  const lines = [[...headers, ...extra].map(csvCell).join(",")];
  for (const trace of data) {
    const name = trace.name ?? trace.type ?? "";
    if (trace.type === "surface") {
      trace.z.forEach((row, i) =>
        row.forEach((z, j) => {
          const x = Array.isArray(trace.x?.[0]) ? trace.x[i][j] : trace.x?.[j];
          const y = Array.isArray(trace.y?.[0]) ? trace.y[i][j] : trace.y?.[i];
          lines.push([name, x, y, z].map(csvCell).join(","));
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
      lines.push([...cells, ...customCells].map(csvCell).join(","));
    });
  }
  return `${lines.join("\n")}\n`;
}

/**
 * A titled panel holding a plotly figure and its PNG/CSV export buttons.
 * @param {string} title visible heading (text).
 * @param {{data: Object[], layout: Object}} figure
 * @param {string} name base name of the exported files (sanitised).
 * @param {Object} [options] `height` in px, `testid` for tests.
 * @returns {HTMLElement} the panel; the plot is drawn once it is attached.
 */
export function plotPanel(title, figure, name, options = {}) {
  // Setup names are user text: keep file names to letters, digits, dot, dash, underscore.
  const filename = String(name).replace(/[^\p{L}\p{N}._-]+/gu, "_").replace(/^_+|_+$/g, "") || "plot";
  const plot = el("div", { class: "plot", "data-testid": options.testid ?? "plot", role: "img", "aria-label": title });
  plot.style.height = `${options.height ?? 520}px`;
  const pngButton = el("button", {
    type: "button",
    onclick: () => window.Plotly.downloadImage(plot, { format: "png", filename, width: 1400, height: options.height ?? 520 }),
  }, "Export PNG");
  const csvButton = el("button", {
    type: "button",
    onclick: () => downloadText(`${filename}.csv`, figureToCsv(plot.data ?? figure.data, plot.layout ?? figure.layout)),
  }, "Export CSV");
  const panel = el(
    "section",
    { class: "panel plot-panel" },
    el("div", { class: "panel-head" }, el("h3", {}, title), el("div", { class: "toolbar" }, pngButton, csvButton)),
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
    });
  };
  queueMicrotask(draw);
  return panel;
}
