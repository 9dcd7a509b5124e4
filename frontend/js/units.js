// Engineering display units over SI storage (SPEC §2: the boundary is SI, the page may show
// mm, N/mm, km/h, g). Each unit is a factor: display = SI * factor.

export const STANDARD_GRAVITY_MPS2 = 9.80665;

export const UNITS = {
  mm: { factor: 1000, si: "m" },
  "N/mm": { factor: 1e-3, si: "N/m" },
  "km/h": { factor: 3.6, si: "m/s" },
  g: { factor: 1 / STANDARD_GRAVITY_MPS2, si: "m/s²" },
  kW: { factor: 1e-3, si: "W" },
  kPa: { factor: 1e-3, si: "Pa" },
  "N/deg": { factor: Math.PI / 180, si: "N/rad" },
  kg: { factor: 1, si: "kg" },
  "kg·m²": { factor: 1, si: "kg·m²" },
  "N·m": { factor: 1, si: "N·m" },
  "N·m/deg": { factor: 1, si: "N·m/deg" },
  deg: { factor: 1, si: "deg" },
  "deg/deg": { factor: 1, si: "deg/deg" },
  "m²": { factor: 1, si: "m²" },
  "kg/m³": { factor: 1, si: "kg/m³" },
  "%": { factor: 1, si: "%" },
  N: { factor: 1, si: "N" },
  "": { factor: 1, si: "" },
};

function unitFactor(unit) {
  const entry = UNITS[unit];
  if (!entry) throw new Error(`unknown display unit ${unit}`);
  return entry.factor;
}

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
