// Parameter diffs between setup revisions, on flattened dotted paths.

/** Flatten nested JSON into {"mass.total_kg": 1300, ...}; arrays are kept as leaf values. */
export function flatten(obj, prefix = "", out = {}) {
  if (obj === null || typeof obj !== "object" || Array.isArray(obj)) {
    if (prefix) out[prefix] = obj;
    return out;
  }
  const keys = Object.keys(obj);
  if (!keys.length && prefix) out[prefix] = obj;
  for (const key of keys) flatten(obj[key], prefix ? `${prefix}.${key}` : key, out);
  return out;
}

function sameValue(a, b) {
  if (typeof a === "number" && typeof b === "number") return a === b;
  return JSON.stringify(a) === JSON.stringify(b);
}

/**
 * Paths whose values differ across any of the setups.
 * @param {Object[]} setups two or more setup JSON bodies.
 * @returns {{path: string, values: Array}[]} sorted by path; absent values are undefined.
 */
export function diffSetups(setups) {
  const flats = setups.map((setup) => flatten(setup ?? {}));
  const paths = new Set(flats.flatMap((flat) => Object.keys(flat)));
  const rows = [];
  for (const path of [...paths].sort()) {
    const values = flats.map((flat) => flat[path]);
    if (values.some((value) => !sameValue(value, values[0]))) rows.push({ path, values });
  }
  return rows;
}
