//! Units of the dataset outputs (scalars, curve columns, fields), by output name: stored as
//! the `unit` field metadata beside the inputs' units. Names are shared across scenes
//! with one meaning each (a `T_B` is always the bottom temperature in °C).

/// The unit of output `name` as the parameters write units ("m", "degC", "1" for a ratio);
/// `None` for a name this table does not know (its column then carries no unit).
pub fn of(name: &str) -> Option<&'static str> {
    Some(match name {
        // Lengths and displacements, m.
        "corner_x_end" | "corner_y_end" | "mid_tip_x_end" | "mid_tip_y_end" | "tip_x_end" | "tip_y_end" | "x_P"
        | "y_P" | "delta_x_end" | "delta_y_end" | "delta_y_fc_end" | "delta_x_fc_end" | "delta_fc" | "delta_x"
        | "delta_y" | "delta_y_fc" | "delta_x_fc" | "cure_depth" | "uncured_depth" | "depth" | "displacement"
        | "thickness" => "m",
        "T_B" | "T_B_end" | "T_hinge_mean" | "T" => "degC",
        "time" | "t" | "t_c" | "process_time" => "s",
        "rotation_end_deg" | "rotation_deg" => "deg",
        "F" | "F_end" => "N",
        "G" => "Pa",
        "v_opt" | "v" => "m/s",
        "I_opt" | "I_m" | "I" => "W/m2",
        "Gamma" | "Gamma_max" => "J/m",
        "mean_c_a" => "1/m3",
        // Ratios, fractions, stretches, order parameters, normalised quantities, counts.
        "lambda_par_end"
        | "lambda_perp_end"
        | "q_eff_end"
        | "phi"
        | "contraction_end"
        | "Q_eff"
        | "lambda_par"
        | "lambda_perp"
        | "lambda_x"
        | "lambda_y"
        | "contraction"
        | "mean_G_ratio"
        | "mean_c_a_ratio"
        | "mean_rho"
        | "uncured_fraction"
        | "delta_ratio_end"
        | "delta_prime_end"
        | "tau_prime"
        | "uncured_path"
        | "load_point_uncured"
        | "xi"
        | "rho"
        | "c_a_ratio"
        | "G_ratio"
        | "t_star"
        | "v_prime_opt"
        | "I_prime_opt"
        | "h_opt"
        | "delta_prime_opt"
        | "Gamma_prime_opt"
        | "forward_evaluations"
        | "forward_failures"
        | "weight"
        | "v_prime"
        | "I_prime"
        | "h"
        | "delta_prime"
        | "Gamma_prime"
        | "layer" => "1",
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    /// Every output a shipped scene declares has a unit.
    #[test]
    fn every_declared_output_has_a_unit() {
        for s in crate::scene::registry() {
            let d = s.outputs();
            let names = d.scalars.iter().copied().chain(d.curves.iter().flat_map(|(_, cols)| cols.iter().copied()));
            for n in names {
                assert!(super::of(n).is_some(), "scene {}: output {n} has no unit", s.name());
            }
        }
    }
}
