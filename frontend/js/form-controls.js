// Small form controls of the run panel's forms: a labelled row, a number typed as text (a
// decimal comma accepted, `parseDecimal`), read with an error that names the field.

import { el } from "./dom.js";
import { parseDecimal } from "./units.js";

/** A labelled row of the run panel: label, control, unit. */
export function field(id, label, control, unit) {
  return el("div", { class: "field" }, el("label", { for: id }, label), el("div", { class: "control" }, control, unit ? el("span", { class: "unit" }, unit) : null));
}

/** A text input for a number (decimal comma accepted). */
export function textInput(id, value, size = 8, attrs = {}) {
  return el("input", { type: "text", id, value: value === null || value === undefined ? "" : String(value), inputmode: "decimal", size, class: "number", ...attrs });
}

/**
 * The number typed in an input; an Error naming the field when it is not one.
 * @param {HTMLInputElement} input
 * @param {string} label what the message calls the field.
 * @param {Object} [options] `integer`: a whole number; `optional`: empty text gives null.
 */
export function readNumber(input, label, { integer = false, optional = false } = {}) {
  const { value, error } = parseDecimal(input.value);
  if (error) throw new Error(`${label}: ${error}`);
  if (value === null) {
    if (optional) return null;
    throw new Error(`${label}: a number is required`);
  }
  if (integer && !Number.isInteger(value)) throw new Error(`${label}: a whole number is required (got ${input.value})`);
  return value;
}
