// The lap's run-panel form (SPEC §8): a stored or uploaded track, mesh, closed or open, start
// speed, car states, a measured lap, and the g-g-V's speed set. Tracks (and measured laps, as
// logged laps) are uploaded to `POST /api/tracks`, which answers what the track is; a job names
// them by sha256.

import { ApiError, api } from "../api.js";
import { append, clear, el } from "../dom.js";
import { field, readNumber, textInput } from "../form-controls.js";
import { fmt, parseList } from "../units.js";

/** "oval.csv — centreline, 1.343 km, closed, 2 corners, tightest radius 80 m". */
export function trackSummary(track) {
  const parts = [
    track.form,
    typeof track.length_m === "number" ? `${fmt(track.length_m / 1000, 4)} km` : null,
    track.closed === true ? "closed" : track.closed === false ? "open" : null,
    typeof track.corners === "number" ? `${track.corners} corner${track.corners === 1 ? "" : "s"}` : null,
    typeof track.tightest_radius_m === "number" ? `tightest radius ${fmt(track.tightest_radius_m, 3)} m` : null,
  ].filter(Boolean);
  return `${track.name || track.filename} — ${parts.join(", ")}`;
}

const lapFirst = (track) => ({ measured: 2, logged: 1 })[track.form] ?? 0;

/**
 * The lap form (a lap needs no more of the setup than the job's revision).
 * @returns {{node: HTMLElement, params: () => Promise<Object>}}
 */
export function lapForm() {
  const tracks = new Map();
  const trackSelect = el("select", { id: "lap-track" }, el("option", { value: "" }, "Loading tracks…"));
  const measuredSelect = el("select", { id: "lap-measured" }, el("option", { value: "" }, "none"));
  const summary = el("p", { class: "muted", "data-testid": "lap-track-summary", "aria-live": "polite" });
  const listError = el("p", { class: "field-error", role: "alert", hidden: true, "data-testid": "lap-tracks-error" });
  const uploadError = el("p", { class: "field-error", role: "alert", hidden: true, id: "lap-upload-error" });
  const trackFile = el("input", { type: "file", id: "lap-track-file", accept: ".csv,text/csv" });
  const trackName = el("input", { type: "text", id: "lap-track-name", size: 18, placeholder: "name (optional)" });
  const measuredFile = el("input", { type: "file", id: "lap-measured-file", accept: ".csv,text/csv" });
  const closed = el("select", { id: "lap-closed" }, el("option", { value: "closed" }, "closed (a circuit)"), el("option", { value: "open" }, "open (a sprint)"));
  const startSpeed = textInput("lap-start-speed", 0);
  const mesh = textInput("lap-mesh", 2);
  const states = el("input", { type: "checkbox", id: "lap-states" });
  const speeds = el("input", { type: "text", id: "lap-speeds", size: 24, placeholder: "default set" });
  const speedCount = textInput("lap-speed-count", 8, 4);
  const axLevels = textInput("lap-ax-levels", 9, 4);
  const startRow = field(startSpeed.id, "Start speed (open track)", startSpeed, "km/h");
  startRow.hidden = true;
  const speedCountRow = field(speedCount.id, "g-g-V speeds (default set)", speedCount, "");

  const fillSelects = (pick = {}) => {
    const keep = { track: pick.track ?? trackSelect.value, measured: pick.measured ?? measuredSelect.value };
    // A measured lap (form `measured`: distance or time and speed, no path) is no track.
    const options = [...tracks.values()].filter((t) => t.form !== "measured").map((t) => [t.sha256, trackSummary(t)]);
    append(clear(trackSelect), [
      el("option", { value: "" }, options.length ? "pick a track…" : "no stored track: upload one"),
      options.map(([sha, text]) => el("option", { value: sha, selected: sha === keep.track }, text)),
    ]);
    append(clear(measuredSelect), [
      el("option", { value: "" }, "none"),
      // Measured and logged laps first; any stored file can be picked.
      [...tracks.values()]
        .sort((a, b) => lapFirst(b) - lapFirst(a))
        .map((t) => el("option", { value: t.sha256, selected: t.sha256 === keep.measured }, trackSummary(t))),
    ]);
    syncTrack();
  };
  const syncTrack = () => {
    const track = tracks.get(trackSelect.value);
    summary.textContent = track ? trackSummary(track) : "";
    if (track && typeof track.closed === "boolean") closed.value = track.closed ? "closed" : "open";
    startRow.hidden = closed.value !== "open";
  };
  trackSelect.addEventListener("change", syncTrack);
  closed.addEventListener("change", () => {
    startRow.hidden = closed.value !== "open";
  });
  speeds.addEventListener("input", () => {
    speedCountRow.hidden = speeds.value.trim() !== "";
  });

  const upload = async (input, name) => {
    uploadError.hidden = true;
    const file = input.files?.[0];
    if (!file) return null;
    const body = new FormData();
    body.append("file", file, file.name);
    if (name) body.append("name", name);
    try {
      const track = await api.post("/api/tracks", body);
      tracks.set(track.sha256, track);
      return track;
    } catch (error) {
      const message = error instanceof ApiError ? error.fieldErrors.map((e) => e.message).join("; ") || error.message : String(error.message ?? error);
      // The service's message names the file (file:line: …); others get the name in front.
      uploadError.textContent = message.startsWith(file.name) ? message : `${file.name}: ${message}`;
      uploadError.hidden = false;
      return null;
    } finally {
      input.value = "";
    }
  };
  trackFile.addEventListener("change", async () => {
    const track = await upload(trackFile, trackName.value.trim());
    if (track?.form === "measured") {
      fillSelects({ measured: track.sha256 });
      uploadError.textContent = `${track.filename}: a measured lap (no path), so it is picked as the measured lap; a track needs curvature, a centreline or a logged lap.`;
      uploadError.hidden = false;
    } else if (track) fillSelects({ track: track.sha256 });
  });
  measuredFile.addEventListener("change", async () => {
    const track = await upload(measuredFile, "");
    if (track) fillSelects({ measured: track.sha256 });
  });

  const loaded = api
    .all("/api/tracks", {}, 100)
    .then((rows) => {
      for (const track of rows) tracks.set(track.sha256, track);
      fillSelects();
    })
    .catch((error) => {
      listError.textContent = `The track library could not be read: ${error.message ?? error}`;
      listError.hidden = false;
      fillSelects();
    });

  const node = el(
    "div",
    { "data-testid": "lap-form" },
    field(trackSelect.id, "Track", trackSelect),
    el("div", { class: "field" }, el("label", { for: trackFile.id }, "or upload a track CSV"), el("div", { class: "control" }, trackFile, trackName)),
    summary,
    listError,
    field(closed.id, "Path", closed),
    startRow,
    field(mesh.id, "Mesh", mesh, "m"),
    field(states.id, "Car state at every point", states),
    field(measuredSelect.id, "Measured lap", measuredSelect),
    el("div", { class: "field" }, el("label", { for: measuredFile.id }, "or upload a logged lap"), el("div", { class: "control" }, measuredFile)),
    uploadError,
    el("p", { class: "muted" }, "The lap runs on the car's own g-g-V: envelopes at these speeds (empty: the default set up to the top speed) with these ax levels."),
    field(speeds.id, "g-g-V speeds", speeds, "km/h"),
    speedCountRow,
    field(axLevels.id, "ax levels per envelope", axLevels),
  );
  return {
    node,
    params: async () => {
      await loaded;
      const track = tracks.get(trackSelect.value);
      if (!track) throw new Error("Track: pick a stored track or upload one");
      const params = {
        track_sha256: track.sha256,
        track_name: track.name || track.filename,
        mesh_m: readNumber(mesh, "Mesh"),
        closed: closed.value === "closed",
        start_speed_kph: closed.value === "open" ? readNumber(startSpeed, "Start speed") : 0,
        states: states.checked,
        ax_levels: readNumber(axLevels, "ax levels", { integer: true }),
      };
      const list = parseList(speeds.value);
      if (list.error) throw new Error(`g-g-V speeds: ${list.error}`);
      if (list.values.length) params.speeds_kph = list.values;
      else params.speed_count = readNumber(speedCount, "g-g-V speeds", { integer: true });
      const measured = tracks.get(measuredSelect.value);
      if (measured) {
        params.measured_sha256 = measured.sha256;
        params.measured_name = measured.name || measured.filename;
      }
      return params;
    },
  };
}
