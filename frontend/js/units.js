// Every unit table of the dashboard (issue 10: one module). The service speaks SI with the unit
// in each name (SPEC §2); the page shows engineering units (mm, N/mm, km/h, g). Each display
// unit is a factor: display = SI * factor.

export const STANDARD_GRAVITY_MPS2 = 9.80665;
export const KPH_PER_MPS = 3.6;
export const DEG_PER_RAD = 180 / Math.PI;

export const UNITS = {
  mm: { factor: 1000, si: "m" },
  "N/mm": { factor: 1e-3, si: "N/m" },
  "km/h": { factor: KPH_PER_MPS, si: "m/s" },
  g: { factor: 1 / STANDARD_GRAVITY_MPS2, si: "m/s²" },
  kW: { factor: 1e-3, si: "W" },
  kPa: { factor: 1e-3, si: "Pa" },
  "N/deg": { factor: 1 / DEG_PER_RAD, si: "N/rad" },
  "%": { factor: 1, si: "%" },
  kg: { factor: 1, si: "kg" },
  "kg·m²": { factor: 1, si: "kg·m²" },
  "N·m": { factor: 1, si: "N·m" },
  "N·m/deg": { factor: 1, si: "N·m/deg" },
  deg: { factor: 1, si: "deg" },
  "deg/deg": { factor: 1, si: "deg/deg" },
  "deg/g": { factor: 1, si: "deg/g" },
  "m²": { factor: 1, si: "m²" },
  "kg/m³": { factor: 1, si: "kg/m³" },
  "rad/s": { factor: 1, si: "rad/s" },
  Hz: { factor: 1, si: "Hz" },
  m: { factor: 1, si: "m" },
  s: { factor: 1, si: "s" },
  "1/s": { factor: 1, si: "1/s" },
  "1/m": { factor: 1, si: "1/m" },
  N: { factor: 1, si: "N" },
  "": { factor: 1, si: "" },
};

// SI suffixes of result and parameter names -> display unit (longest suffixes first, so
// `_Nm_per_deg` wins over `_deg`).
export const SI_SUFFIXES = [
  ["_deg_per_g", "deg/g"],
  ["_Nm_per_deg", "N·m/deg"],
  ["_N_per_deg", "N/deg"],
  ["_N_per_rad", "N/deg"],
  ["_N_per_m", "N/mm"],
  ["_mps2", "g"],
  ["_radps", "rad/s"],
  ["_mps", "km/h"],
  ["_kph", "km/h", 1],
  ["_Nm", "N·m"],
  ["_deg", "deg"],
  ["_Hz", "Hz"],
  ["_per_s", "1/s"],
  ["_1pm", "1/m"],
  ["_s", "s"],
  ["_kg", "kg"],
  ["_N", "N"],
  ["_m", "mm"],
  ["_W", "kW"],
  ["_g", "g", 1],
];

/**
 * The display unit of an SI-suffixed name and the factor from its value.
 * @param {string} key e.g. `max_trim_ay_mps2`, `speed_kph`.
 * @returns {{stem: string, unit: string, factor: number}} `stem` without the suffix.
 */
export function unitOfName(key) {
  for (const [suffix, unit, factor] of SI_SUFFIXES) {
    if (key.length > suffix.length && key.endsWith(suffix)) {
      return { stem: key.slice(0, -suffix.length), unit, factor: factor ?? UNITS[unit].factor };
    }
  }
  return { stem: key, unit: "", factor: 1 };
}

function unitFactor(unit) {
  const entry = UNITS[unit];
  if (!entry) throw new Error(`unknown display unit ${unit}`);
  return entry.factor;
}

/** Speed [m/s] -> [km/h]. */
export const kph = (speedMps) => speedMps * KPH_PER_MPS;
/** Speed [km/h] -> [m/s]. */
export const mps = (speedKph) => speedKph / KPH_PER_MPS;
/** Acceleration [m/s²] -> [g]; null stays null. */
export const inG = (accelMps2) => (accelMps2 === null || accelMps2 === undefined ? null : accelMps2 / STANDARD_GRAVITY_MPS2);
/** Acceleration [g] -> [m/s²]. */
export const fromG = (accelG) => accelG * STANDARD_GRAVITY_MPS2;

/** SI value -> display value, rounded to 10 significant digits to hide binary noise. */
export function toDisplay(valueSi, unit) {
  if (valueSi === null || valueSi === undefined) return null;
  return Number((valueSi * unitFactor(unit)).toPrecision(10));
}

/** Display value -> SI value. */
export function fromDisplay(valueDisplay, unit) {
  if (valueDisplay === null || valueDisplay === undefined) return null;
  return valueDisplay / unitFactor(unit);
}

/** Format a number for tables: fixed significant digits, no exponent for usual magnitudes. */
export function fmt(value, digits = 4) {
  if (value === null || value === undefined || Number.isNaN(value)) return "–";
  if (typeof value !== "number") return String(value);
  if (value === 0) return "0";
  const magnitude = Math.abs(value);
  if (magnitude >= 1e6 || magnitude < 1e-3) return value.toExponential(digits - 1);
  return String(Number(value.toPrecision(digits)));
}

const PLAIN_NUMBER = /^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$/;
const COMMA_DECIMAL = /^[+-]?\d*,\d+$|^[+-]?\d+,$/;

/**
 * Read a number as typed: `1450.5`, the decimal comma `1450,5`, or an exponent `1.6e5`.
 *
 * Refuses what is ambiguous (`1,450.5`, `1.450,5`, `1,450,5`) rather than guess a factor of
 * ten or a thousand (issue 15: `1450,5` became 14505).
 * @returns {{value: number|null, error: string|null}} null value for empty text.
 */
export function parseDecimal(text) {
  const trimmed = String(text ?? "").trim().replace(/\s+/g, "");
  if (trimmed === "") return { value: null, error: null };
  if (PLAIN_NUMBER.test(trimmed)) return { value: Number(trimmed), error: null };
  if (COMMA_DECIMAL.test(trimmed)) return { value: Number(trimmed.replace(",", ".")), error: null };
  if (trimmed.includes(",") && trimmed.includes(".")) {
    return { value: null, error: `use one decimal separator, a point or a comma, and no thousands separator (got ${text})` };
  }
  if ((trimmed.match(/,/g) ?? []).length > 1) {
    return { value: null, error: `more than one decimal comma (got ${text})` };
  }
  return { value: null, error: `not a number (got ${text})` };
}

const NUMBER = "[-+]?(?:\\d+\\.?\\d*|\\.\\d+)(?:e[-+]?\\d+)?";

/**
 * A service message about an SI value, in the field's display unit: "must be > 0 (got -50000)"
 * for a spring becomes "must be > 0 N/mm (got -50)". Bounds get the unit, the value does not
 * (it is the one the user typed, beside the unit of the field).
 */
export function displayMessage(message, unit) {
  if (!unit || !UNITS[unit]) return String(message);
  return withUnitAfterBounds(message, unit, unitFactor(unit));
}

function show(numberText, factor) {
  return fmt(Number(numberText) * factor, 6);
}

function withUnitAfterBounds(message, unit, factor) {
  let text = String(message);
  text = text.replace(new RegExp(`\\(got (${NUMBER})\\)`, "gi"), (_, value) => `(got ${show(value, factor)})`);
  text = text.replace(
    new RegExp(`\\b(in|within) ([[(])(${NUMBER}), (${NUMBER})([\\])])`, "gi"),
    (_, word, open, low, high, close) => `${word} ${open}${show(low, factor)}, ${show(high, factor)}${close} ${unit}`,
  );
  text = text.replace(new RegExp(`(>=|<=|>|<) (${NUMBER})(?![\\d.])`, "g"), (_, op, value) => `${op} ${show(value, factor)} ${unit}`);
  return text;
}

/**
 * A list of numbers as typed: separated by `;` when there is one (so `60,5; 100` keeps its
 * decimal comma), else by commas or blanks.
 * @returns {{values: number[], error: string|null}}
 */
export function parseList(text) {
  const raw = String(text ?? "");
  const items = (raw.includes(";") ? raw.split(";") : raw.split(/[,\s]+/)).map((s) => s.trim()).filter((s) => s !== "");
  const values = [];
  for (const item of items) {
    const { value, error } = parseDecimal(item);
    if (error) return { values: [], error };
    values.push(value);
  }
  return { values, error: null };
}
