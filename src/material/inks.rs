//! The two measured printed inks (LTNI, HTNI, data in data/inks) and the order laws fitted
//! to them, which scenes take by name (`material.ink = "ltni"`). The fit itself and the
//! comparison with the measured blocked stress are in `studies::inks`.

use serde::Serialize;

use super::lce::OrderLaw;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Ink {
    Ltni,
    Htni,
}

impl Ink {
    pub const ALL: [Ink; 2] = [Ink::Ltni, Ink::Htni];

    /// The spelling used in the data files' column names.
    pub fn label(self) -> &'static str {
        match self {
            Ink::Ltni => "LTNI",
            Ink::Htni => "HTNI",
        }
    }

    pub fn from_name(name: &str) -> Option<Ink> {
        Ink::ALL.into_iter().find(|ink| ink.label().eq_ignore_ascii_case(name))
    }
}

/// The presets were fitted with the strip stress-free at this temperature.
pub const PRESET_T_REF: f64 = 25.0;

/// LTNI: `studies::inks::fit_order_law` on data/inks/actuation_strain_vs_T.csv, 4 significant digits; the test
/// `presets_match_fit_and_meet_the_rms_bound` fails if the fit moves away from them.
pub const LTNI: OrderLaw = OrderLaw { q0: 0.5563, t_ni: 44.17, c: 4.066 };
/// HTNI, obtained and guarded like [`LTNI`].
pub const HTNI: OrderLaw = OrderLaw { q0: 0.8192, t_ni: 109.1, c: 15.14 };

const PRESET_NAMES: [&str; 2] = ["ltni", "htni"];

pub fn preset_names() -> &'static [&'static str] {
    &PRESET_NAMES
}

/// The fitted order law of a printed ink by name, case-insensitive.
pub fn preset(name: &str) -> Option<OrderLaw> {
    match Ink::from_name(name)? {
        Ink::Ltni => Some(LTNI),
        Ink::Htni => Some(HTNI),
    }
}
