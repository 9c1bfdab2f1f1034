// Preset cases of the form: the datum shaft (model.md §9, cases/datum-shaft.json) and the
// thesis' table 3.1 case (tests/engine_verification.rs, cases/thesis-table-3-1.json) in both
// of its columns, physical and dimensionless.

/** A case as the form holds it: the document a POST /v1/simulations takes. */
export type CaseDoc = Record<string, unknown>;

export interface Preset {
  id: string;
  /** Short enough for the drop-down at the form's width (a phone's too). */
  label: string;
  /** The whole description, the option's tooltip. */
  title: string;
  case: CaseDoc;
}

const DATUM_PHYSICAL = {
  effective_mass_kg: 6950,
  span_m: 6.1,
  youngs_modulus_pa: 2.0e11,
  area_m2: 7.213e-3,
  midspan_stiffness_n_per_m: 427000,
  bunton_stiffness_n_per_m: 2.633e7,
  axial_spring_stiffness_n_per_m: 4.9145e7,
  axial_load_ratio: 0.5,
  hoisting_speed_m_s: 15.24,
  impact_velocity_m_s: 1.0,
  impact_position: 0.5,
};

// Table 3.1: k_g = 810 kN/m is 427 kN/m times the continuity factor; k̄ = 1000 makes the axial
// springs negligible (k_a = EA/(1000 l)).
const TABLE_3_1_PHYSICAL = {
  effective_mass_kg: 6950,
  span_m: 6.1,
  youngs_modulus_pa: 2.0e11,
  area_m2: 7.213e-3,
  midspan_stiffness_n_per_m: 427000,
  continuity_factor: 810 / 427,
  bunton_stiffness_n_per_m: 2.633e7,
  axial_spring_stiffness_n_per_m: (2.0e11 * 7.213e-3) / (1000 * 6.1),
  axial_load_ratio: 0.0,
  hoisting_speed_m_s: 15.24,
  impact_velocity_m_s: 1.0,
  impact_position: 0.1,
};

export const PRESETS: Preset[] = [
  {
    id: "datum",
    label: "Datum shaft (p = 0.5)",
    title: "Datum shaft, physical inputs, p = 0.5, ξ0 = 0.5",
    case: { physical: DATUM_PHYSICAL, history: { points: 200 } },
  },
  {
    id: "datum-dimensionless",
    label: "Datum shaft (dimensionless)",
    title: "Datum shaft, dimensionless inputs",
    case: {
      dimensionless: { r: 61.663, k_bar: 4.812, p: 0.5, v_bar: 0.3187, xi0: 0.5, y_dot0: 3.41 },
      history: { points: 200 },
    },
  },
  {
    id: "table-3-1",
    label: "Table 3.1, Pretorius",
    title: "Thesis table 3.1 — Pretorius column (converged)",
    case: { physical: TABLE_3_1_PHYSICAL, history: { points: 200 } },
  },
  {
    id: "table-3-1-uctstiff",
    label: "Table 3.1, UCTSTIFF",
    title: "Thesis table 3.1 — UCTSTIFF column (Newmark, Δτ = 0.01, N = 3)",
    case: {
      physical: TABLE_3_1_PHYSICAL,
      solver: { method: "newmark", time_step: 0.01, fourier_terms: 3 },
      history: { points: 200 },
    },
  },
  {
    id: "table-3-1-dimensionless",
    label: "Table 3.1 (dimensionless)",
    title: "Thesis table 3.1, dimensionless: r = 32.506, k̄ = 1000, V̄s = 0.2314, N = 3",
    case: {
      // The physical case above reduced by the service (model.md §3).
      dimensionless: { r: 32.5061728, k_bar: 1000, p: 0, v_bar: 0.2314222, xi0: 0.1, y_dot0: 2.4759096 },
      history: { points: 200 },
    },
  },
];
