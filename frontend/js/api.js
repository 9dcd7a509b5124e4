// Thin client for the cornerlab REST API (SPEC §7, under /api).

export class ApiError extends Error {
  /**
   * @param {number} status HTTP status.
   * @param {*} detail the body's `detail` (FastAPI) or the whole body.
   */
  constructor(status, detail) {
    super(describeDetail(status, detail));
    this.status = status;
    this.detail = detail;
  }

  /** Field errors as [{path: "mass.total_kg", message}] (empty when none). */
  get fieldErrors() {
    return fieldErrors(this.detail);
  }
}

function describeDetail(status, detail) {
  if (status === 401) {
    const reason = typeof detail === "string" ? detail : "a token is needed";
    return `${reason} — set your API token under “Token” in the menu`;
  }
  if (typeof detail === "string") return `${status}: ${detail}`;
  const errors = fieldErrors(detail);
  if (errors.length) return errors.map((e) => (e.path ? `${e.path}: ${e.message}` : e.message)).join("; ");
  return `HTTP ${status}`;
}

// Path segments that locate the setup inside a request rather than a field of it.
const WRAPPER_SEGMENTS = new Set(["body", "setup"]);

/**
 * Normalise a 422 body into [{path, message}] with dotted setup paths.
 *
 * Accepts FastAPI/pydantic `[{loc, msg}]`, `{field|path|loc, message|msg}` objects, or
 * strings of the form "mass.total_kg: must be > 0".
 */
export function fieldErrors(detail) {
  if (detail === null || detail === undefined) return [];
  if (typeof detail === "object" && !Array.isArray(detail) && "detail" in detail) {
    return fieldErrors(detail.detail);
  }
  const items = Array.isArray(detail) ? detail : [detail];
  return items.map((item) => {
    if (typeof item === "string") {
      const match = item.match(/^([A-Za-z_][\w.[\]]*):\s*(.*)$/s);
      return match ? { path: cleanPath(match[1].split(".")), message: match[2] } : { path: "", message: item };
    }
    const loc = item.loc ?? item.field ?? item.path ?? "";
    const segments = Array.isArray(loc) ? loc : String(loc).split(".");
    return { path: cleanPath(segments), message: String(item.msg ?? item.message ?? JSON.stringify(item)) };
  });
}

function cleanPath(segments) {
  const out = segments.map(String).filter((s) => s !== "");
  while (out.length && WRAPPER_SEGMENTS.has(out[0])) out.shift();
  return out.join(".");
}

async function request(method, path, body, { raw = false } = {}) {
  const init = { method, headers: { Accept: "application/json" } };
  const token = localStorage.getItem("cornerlab.token");
  if (token) init.headers.Authorization = `Bearer ${token}`;
  if (body instanceof FormData) init.body = body;
  else if (body !== undefined) {
    init.headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  const response = await fetch(path, init);
  if (!response.ok) {
    let detail = null;
    const text = await response.text();
    try {
      detail = JSON.parse(text);
      if (detail && typeof detail === "object" && "detail" in detail) detail = detail.detail;
    } catch {
      detail = text || response.statusText;
    }
    throw new ApiError(response.status, detail);
  }
  if (raw) return response;
  if (response.status === 204) return null;
  return response.json();
}

function withQuery(path, params = {}) {
  const query = new URLSearchParams();
  for (const [key, value] of Object.entries(params)) {
    if (value !== undefined && value !== null && value !== "") query.set(key, String(value));
  }
  const text = query.toString();
  return text ? `${path}${path.includes("?") ? "&" : "?"}${text}` : path;
}

/**
 * One page of a list endpoint (SPEC §7: `limit`, `offset`, answer `{"data", "total"}`).
 * @returns {Promise<{data: Object[], total: number}>}
 */
async function page(path, { limit = 50, offset = 0, ...filters } = {}) {
  const body = await request("GET", withQuery(path, { ...filters, limit, offset }));
  const data = body.data ?? body;
  return { data, total: typeof body.total === "number" ? body.total : data.length };
}

/** Every item of a list endpoint, fetched page by page (team history beyond one page). */
async function all(path, filters = {}, pageSize = 500) {
  const items = [];
  for (;;) {
    const { data, total } = await page(path, { ...filters, limit: pageSize, offset: items.length });
    items.push(...data);
    if (!data.length || items.length >= total || data.length < pageSize) return items;
  }
}

export const api = {
  get: (path) => request("GET", path),
  post: (path, body) => request("POST", path, body ?? {}),
  patch: (path, body) => request("PATCH", path, body ?? {}),
  raw: (path) => request("GET", path, undefined, { raw: true }),
  page,
  all,
  withQuery,
};
