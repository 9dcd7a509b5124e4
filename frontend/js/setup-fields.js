// The setup editor's field groups (SPEC §3). `path` is the SI field of the setup JSON, `unit`
// the display unit (see units.js). Fields not listed here (tables, aero maps, extensions) are
// carried through unchanged when a revision is saved.

const axle = (side) => [
  { path: `suspension.${side}.spring_rate_N_per_m`, label: "Spring rate", unit: "N/mm" },
  { path: `suspension.${side}.motion_ratio`, label: "Motion ratio (spring/wheel)", unit: "" },
  { path: `suspension.${side}.arb_roll_stiffness_Nm_per_deg`, label: "Anti-roll bar", unit: "N·m/deg" },
  { path: `suspension.${side}.roll_centre_height_m`, label: "Roll-centre height", unit: "mm" },
  { path: `suspension.${side}.static_camber_deg`, label: "Static camber", unit: "deg" },
  { path: `suspension.${side}.static_toe_deg`, label: "Static toe (+ in)", unit: "deg" },
  { path: `suspension.${side}.camber_per_roll_deg_per_deg`, label: "Camber per roll", unit: "deg/deg" },
];

const tyre = (side) => ({ path: `tyres.${side}`, label: `${side === "front" ? "Front" : "Rear"} tyre`, kind: "tyre" });

const differential = (side) => ({
  path: `differential.${side}`,
  label: `${side === "front" ? "Front" : "Rear"} differential`,
  kind: "differential",
});

export const FIELD_GROUPS = [
  {
    title: "Setup",
    fields: [
      { path: "name", label: "Name", kind: "text" },
      { path: "notes", label: "Notes (#words become tags)", kind: "textarea" },
    ],
  },
  {
    title: "Mass",
    fields: [
      { path: "mass.total_kg", label: "Total mass", unit: "kg" },
      { path: "mass.cg_to_front_axle_m", label: "CG to front axle (a)", unit: "mm" },
      { path: "mass.cg_height_m", label: "CG height", unit: "mm" },
      { path: "mass.yaw_inertia_kgm2", label: "Yaw inertia", unit: "kg·m²" },
      { path: "mass.unsprung_front_kg", label: "Unsprung front (axle)", unit: "kg" },
      { path: "mass.unsprung_rear_kg", label: "Unsprung rear (axle)", unit: "kg" },
      { path: "mass.unsprung_cg_height_front_m", label: "Unsprung CG height front", unit: "mm" },
      { path: "mass.unsprung_cg_height_rear_m", label: "Unsprung CG height rear", unit: "mm" },
    ],
  },
  {
    title: "Geometry",
    fields: [
      { path: "geometry.wheelbase_m", label: "Wheelbase", unit: "mm" },
      { path: "geometry.track_front_m", label: "Track front", unit: "mm" },
      { path: "geometry.track_rear_m", label: "Track rear", unit: "mm" },
    ],
  },
  { title: "Front suspension", fields: axle("front") },
  { title: "Rear suspension", fields: axle("rear") },
  {
    title: "Chassis",
    fields: [
      {
        path: "suspension.chassis_torsional_stiffness_Nm_per_deg",
        label: "Torsional stiffness (empty = rigid)",
        unit: "N·m/deg",
        nullable: true,
      },
    ],
  },
  {
    title: "Tyres",
    wide: true,
    fields: [
      tyre("front"),
      tyre("rear"),
      { path: "tyres.vertical_stiffness_N_per_m", label: "Vertical stiffness", unit: "N/mm" },
      { path: "tyres.unloaded_radius_m", label: "Unloaded radius", unit: "mm" },
      { path: "tyres.rolling_resistance_coefficient", label: "Rolling resistance coefficient", unit: "" },
    ],
  },
  {
    title: "Steering",
    fields: [
      { path: "steering.ratio", label: "Steering ratio", unit: "" },
      { path: "steering.ackermann_percent", label: "Ackermann", unit: "%" },
    ],
  },
  {
    title: "Aero",
    fields: [
      { path: "aero.downforce_area_m2", label: "Downforce area C_L·A", unit: "m²" },
      { path: "aero.drag_area_m2", label: "Drag area C_D·A", unit: "m²" },
      { path: "aero.balance_front", label: "Balance front (0..1)", unit: "" },
      { path: "aero.air_density_kg_per_m3", label: "Air density", unit: "kg/m³" },
      { path: "aero.centre_of_pressure_height_m", label: "Centre of pressure height", unit: "mm" },
    ],
  },
  {
    title: "Powertrain",
    fields: [
      { path: "powertrain.layout", label: "Layout", kind: "select", options: ["FWD", "RWD", "AWD"] },
      { path: "powertrain.max_power_W", label: "Max power", unit: "kW" },
      { path: "powertrain.max_wheel_torque_Nm", label: "Max wheel torque (total)", unit: "N·m" },
      { path: "powertrain.awd_front_share", label: "AWD front share (0..1)", unit: "" },
      { path: "powertrain.engine_braking_torque_Nm", label: "Engine braking (overrun, wheels)", unit: "N·m" },
    ],
  },
  { title: "Differentials", fields: [differential("front"), differential("rear")] },
  {
    title: "Brakes",
    fields: [
      { path: "brakes.max_torque_Nm", label: "Max torque (all wheels)", unit: "N·m" },
      { path: "brakes.front_share", label: "Front share (0..1)", unit: "" },
    ],
  },
];

// Tyre model parameters by model (SPEC §4); `mf` references a file of the tyre library.
export const TYRE_MODEL_FIELDS = {
  linear: [
    { key: "cornering_stiffness_N_per_rad", label: "Cornering stiffness", unit: "N/deg" },
    { key: "longitudinal_stiffness_N", label: "Longitudinal stiffness", unit: "N" },
    { key: "camber_stiffness_N_per_rad", label: "Camber stiffness", unit: "N/deg", nullable: true },
  ],
  simple_mf: [],
  mf: [],
};

export const DIFFERENTIAL_TYPES = ["open", "locked", "lsd"];

/** Read a dotted path from an object (undefined when absent). */
export function getPath(obj, path) {
  return path.split(".").reduce((node, key) => (node === null || node === undefined ? undefined : node[key]), obj);
}

/** Write a dotted path, creating intermediate objects. */
export function setPath(obj, path, value) {
  const keys = path.split(".");
  let node = obj;
  for (const key of keys.slice(0, -1)) {
    if (node[key] === null || typeof node[key] !== "object") node[key] = {};
    node = node[key];
  }
  node[keys[keys.length - 1]] = value;
}

/** Remove a dotted path. */
export function deletePath(obj, path) {
  const keys = path.split(".");
  const parent = getPath(obj, keys.slice(0, -1).join(".")) ?? (keys.length === 1 ? obj : undefined);
  if (parent && typeof parent === "object") delete parent[keys[keys.length - 1]];
}

/** Every field path of the form, for matching validation errors to inputs. */
export function allFieldPaths() {
  return FIELD_GROUPS.flatMap((group) => group.fields.map((field) => field.path));
}

/** The display unit of a setup path, for diffs (null when the path is not a form field). */
export function unitOfPath(path) {
  for (const group of FIELD_GROUPS) {
    for (const field of group.fields) if (field.path === path) return field.unit ?? null;
  }
  return null;
}

/** "Rear suspension: Spring rate" for a form field path (the path itself otherwise). */
export function labelOfPath(path) {
  for (const group of FIELD_GROUPS) {
    for (const field of group.fields) if (field.path === path) return `${group.title}: ${field.label}`;
  }
  return path;
}
