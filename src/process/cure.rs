//! From degree of cure to stiffness (thesis Eqs. 5.6, 5.34; docs/model.md §4.3).
//!
//! G = Ḡ exp(γ(ρ − 1)) above the gel point. Below it the thesis sets c_a = 0; a body with
//! zero modulus cannot be loaded, so the mechanics gets an ersatz G_min (default 1e-6 Ḡ)
//! and the point is flagged uncured. Reported chain densities keep the physical c_a = 0.

/// Boltzmann constant, J/K.
pub const K_B: f64 = 1.380649e-23;

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CureLaw {
    /// Modulus of the fully cured polymer Ḡ, Pa.
    pub g_bar: f64,
    /// Stiffening exponent γ.
    pub gamma: f64,
    /// Gel point ρ_gel in (0, 1).
    pub rho_gel: f64,
    /// Ersatz modulus of uncured material as a fraction of Ḡ.
    pub g_min_ratio: f64,
    /// Absolute temperature for reporting c_a = G/(k_B T), K.
    pub temperature: f64,
}

/// Modulus at one point and whether it is below the gel point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stiffness {
    pub g: f64,
    pub uncured: bool,
}

impl CureLaw {
    /// Ḡ = 267 MPa, γ = 3 (thesis sect. 5.5); ρ_gel = 0.1 and T = 298.15 K assumed.
    pub fn thesis() -> Self {
        Self { g_bar: 267e6, gamma: 3.0, rho_gel: 0.1, g_min_ratio: 1e-6, temperature: 298.15 }
    }

    pub fn validate(&self) -> Result<(), String> {
        if !(self.g_bar.is_finite() && self.g_bar > 0.0) {
            return Err(format!("cure: Ḡ = {} Pa must be positive", self.g_bar));
        }
        if !(self.gamma.is_finite() && self.gamma >= 0.0) {
            return Err(format!("cure: γ = {} must be ≥ 0", self.gamma));
        }
        if !(self.rho_gel > 0.0 && self.rho_gel < 1.0) {
            return Err(format!("cure: gel point ρ_gel = {} must lie in (0, 1)", self.rho_gel));
        }
        if !(self.g_min_ratio > 0.0 && self.g_min_ratio < 1.0) {
            return Err(format!("cure: G_min/Ḡ = {} must lie in (0, 1)", self.g_min_ratio));
        }
        if !(self.temperature.is_finite() && self.temperature > 0.0) {
            return Err(format!("cure: temperature {} K must be positive", self.temperature));
        }
        Ok(())
    }

    pub fn stiffness(&self, rho: f64) -> Stiffness {
        if rho > self.rho_gel {
            Stiffness { g: self.g_bar * (self.gamma * (rho - 1.0)).exp(), uncured: false }
        } else {
            Stiffness { g: self.g_min_ratio * self.g_bar, uncured: true }
        }
    }

    /// c_a/c̄_a = H(ρ − ρ_gel) exp(γ(ρ − 1)) (Eq. 5.6): zero below the gel point.
    pub fn chain_ratio(&self, rho: f64) -> f64 {
        if rho > self.rho_gel { (self.gamma * (rho - 1.0)).exp() } else { 0.0 }
    }

    /// Chain density c_a = G/(k_B T), 1/m³, of a cured point (0 when uncured).
    pub fn chain_density(&self, rho: f64) -> f64 {
        self.chain_ratio(rho) * self.g_bar / (K_B * self.temperature)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gel_point_and_exponential_stiffening() {
        let law = CureLaw::thesis();
        let s = law.stiffness(1.0);
        assert!(!s.uncured && (s.g - 267e6).abs() < 1e-6);
        let s = law.stiffness(0.5);
        assert!((s.g / 267e6 - (-1.5f64).exp()).abs() < 1e-15);
        let s = law.stiffness(0.1);
        assert!(s.uncured && (s.g - 267.0).abs() < 1e-9);
        assert_eq!(law.chain_ratio(0.05), 0.0);
        assert!((law.chain_ratio(0.7) - (-0.9f64).exp()).abs() < 1e-15);
        // c̄_a = Ḡ/(k_B T) ≈ 6.49e28 1/m³ at 25 °C.
        assert!((law.chain_density(1.0) - 267e6 / (K_B * 298.15)).abs() < 1e-3 * 6.49e28);
        assert!(CureLaw { rho_gel: 1.0, ..law }.validate().is_err());
        assert!(CureLaw { rho_gel: 0.0, ..law }.validate().is_err());
    }
}
