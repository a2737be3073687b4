//! Scanning laser on the irradiated surface (thesis Eqs. 5.9–5.10, 5.19–5.20).
//!
//! Ī(x, τ) = I_m exp(−(x − vτ)²/c) while the spot travels from x = 0 to x = w
//! (0 ≤ τ ≤ t_c = w/v), zero afterwards (the optional dark time). The printed Eq. 5.10
//! lacks the minus sign of the exponent (docs/model.md §4.1); `c` is read as m².
//!
//! Process energy per unit depth, Γ = ∫₀^{t_c} I_m ∫₀^w g dx dτ. With s = vτ,
//! Γ = (I_m/v) ∫₀^w ∫₀^w exp(−(x − s)²/c) dx ds; the inner integral is
//! (√(πc)/2)[erf((w − s)/√c) + erf(s/√c)], both halves integrate to the same value by
//! the symmetry s → w − s, and ∫₀^w erf(u/a) du = w erf(w/a) + (a/√π)(e^{−w²/a²} − 1), so
//!
//!   Γ = (I_m/v) [ √(πc) w erf(w/√c) − c (1 − e^{−w²/c}) ]
//!
//! which tends to I_m √(πc) w / v with a relative correction −√(c/π)/w for w ≫ √c.

use crate::fe::element::gauss_1d;

/// Surface intensity Ī(x, t) seen by the column at abscissa x (W/m²).
pub trait Surface: Sync {
    fn intensity(&self, x: f64, t: f64) -> f64;
}

/// A spatially uniform, constant exposure I0 on [0, until], dark afterwards.
#[derive(Clone, Copy, Debug)]
pub struct Uniform {
    pub i0: f64,
    pub until: f64,
}

impl Surface for Uniform {
    fn intensity(&self, _x: f64, t: f64) -> f64 {
        if t <= self.until { self.i0 } else { 0.0 }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Laser {
    /// Peak intensity I_m, W/m².
    pub i_max: f64,
    /// Scan speed v, m/s.
    pub speed: f64,
    /// Gaussian width parameter c, m² (Ī falls to I_m/e at |x − vτ| = √c).
    pub c: f64,
    /// Scanned length w, m.
    pub width: f64,
    /// Time without light after the scan, s.
    pub dark_time: f64,
}

impl Laser {
    pub fn new(i_max: f64, speed: f64, c: f64, width: f64, dark_time: f64) -> Result<Self, String> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if !pos(i_max) {
            return Err(format!("laser: peak intensity I_m = {i_max} W/m² must be positive"));
        }
        if !pos(speed) {
            return Err(format!("laser: speed v = {speed} m/s must be positive"));
        }
        if !pos(c) {
            return Err(format!("laser: spot parameter c = {c} m² must be positive"));
        }
        if !pos(width) {
            return Err(format!("laser: scan length w = {width} m must be positive"));
        }
        if !(dark_time.is_finite() && dark_time >= 0.0) {
            return Err(format!("laser: dark time {dark_time} s must be non-negative"));
        }
        Ok(Self { i_max, speed, c, width, dark_time })
    }

    /// t_c = w / v.
    pub fn curing_time(&self) -> f64 {
        self.width / self.speed
    }

    /// End of the process: curing time plus dark time.
    pub fn end_time(&self) -> f64 {
        self.curing_time() + self.dark_time
    }

    /// Time for the spot to travel one width √c: the scale a time step must resolve.
    pub fn transit_time(&self) -> f64 {
        self.c.sqrt() / self.speed
    }

    /// Distribution g(x, τ) of Eq. 5.10 (with the minus sign), zero outside [0, t_c].
    pub fn g(&self, x: f64, t: f64) -> f64 {
        if !(0.0..=self.curing_time()).contains(&t) {
            return 0.0;
        }
        let s = x - self.speed * t;
        (-s * s / self.c).exp()
    }

    /// Process energy Γ per unit depth (J/m), closed form (module docs).
    pub fn energy(&self) -> f64 {
        let (w, c) = (self.width, self.c);
        let a = c.sqrt();
        // −c(1 − e^{−w²/c}) written with exp_m1 to keep digits when w ≪ √c.
        self.i_max / self.speed
            * ((std::f64::consts::PI * c).sqrt() * w * libm::erf(w / a) + c * (-(w * w) / c).exp_m1())
    }

    /// Γ ≈ I_m √(πc) w / v, the wide-domain limit.
    pub fn energy_asymptotic(&self) -> f64 {
        self.i_max * (std::f64::consts::PI * self.c).sqrt() * self.width / self.speed
    }

    /// Γ by composite 4-point Gauss–Legendre quadrature of Eq. 5.19–5.20 over x ∈ [0, w]
    /// and τ ∈ [0, t_c], `panels` panels per axis. An independent check of [`Laser::energy`].
    pub fn energy_quadrature(&self, panels: usize) -> f64 {
        let (p, wq) = gauss_1d(4);
        let n = panels.max(1);
        let (hx, ht) = (self.width / n as f64, self.curing_time() / n as f64);
        let mut total = 0.0;
        for it in 0..n {
            for (pt, wt) in p.iter().zip(&wq) {
                let t = (it as f64 + 0.5 * (1.0 + pt)) * ht;
                let mut rate = 0.0;
                for ix in 0..n {
                    for (px, wx) in p.iter().zip(&wq) {
                        let x = (ix as f64 + 0.5 * (1.0 + px)) * hx;
                        rate += wx * 0.5 * hx * self.g(x, t);
                    }
                }
                total += wt * 0.5 * ht * self.i_max * rate;
            }
        }
        total
    }
}

impl Surface for Laser {
    fn intensity(&self, x: f64, t: f64) -> f64 {
        self.i_max * self.g(x, t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The error function of the closed-form energy (libm's) meets the accuracy the energy
    /// tests assume. Reference values: CPython math.erf / math.erfc.
    #[test]
    fn erf_matches_reference_values() {
        use libm::{erf, erfc};
        let table = [
            (1e-4, 0.00011283791633342487),
            (0.1, 0.1124629160182849),
            (0.5, 0.5204998778130465),
            (1.0, 0.8427007929497149),
            (2.0, 0.9953222650189527),
            (2.999, 0.9999777698314002),
            (3.0, 0.9999779095030014),
            (4.0, 0.9999999845827421),
        ];
        for (x, v) in table {
            assert!((erf(x) - v).abs() <= 2e-15 * v, "erf({x}) = {} vs {v}", erf(x));
            assert!((erf(-x) + v).abs() <= 2e-15 * v);
        }
        for (x, v) in [(3.0, 2.2090496998585438e-05), (4.0, 1.541725790028002e-08), (5.0, 1.5374597944280351e-12)] {
            assert!((erfc(x) - v).abs() <= 1e-14 * v, "erfc({x}) = {} vs {v}", erfc(x));
        }
        assert_eq!(erf(0.0), 0.0);
        assert_eq!(erf(40.0), 1.0);
    }

    #[test]
    fn process_energy_closed_form_quadrature_and_limits() {
        let laser = Laser::new(150.0, 1e-3, 1e-6, 0.03, 0.0).unwrap();
        let g = laser.energy();
        // 400 panels of 75 µm resolve the 1 mm spot: quadrature error far below 1e-10.
        let q = laser.energy_quadrature(400);
        assert!((g - q).abs() < 1e-10 * g, "closed form {g} vs quadrature {q}");
        // Γ ∝ 1/v at fixed I_m, w, c (exactly: v only scales the time axis).
        let slow = Laser { speed: 1e-4, ..laser };
        assert!((slow.energy() / g - 10.0).abs() < 1e-12);
        // Wide-domain limit: Γ/(I_m √(πc) w/v) = 1 − √(c/π)/w + O(e^{−w²/c}).
        let ratio = g / laser.energy_asymptotic();
        let expected = 1.0 - (laser.c / std::f64::consts::PI).sqrt() / laser.width;
        assert!((ratio - expected).abs() < 1e-12, "ratio {ratio}");
        for w in [0.03, 0.3, 3.0] {
            let l = Laser { width: w, ..laser };
            let dev = 1.0 - l.energy() / l.energy_asymptotic();
            assert!(dev > 0.0 && dev < laser.c.sqrt() / w, "w = {w}: deviation {dev}");
        }
        // A narrow domain (w ~ √c), where the erf terms matter, still matches quadrature.
        let narrow = Laser { width: 1.5e-3, ..laser };
        let (a, b) = (narrow.energy(), narrow.energy_quadrature(200));
        assert!((a - b).abs() < 1e-11 * a, "{a} vs {b}");
    }

    #[test]
    fn spot_moves_and_switches_off() {
        let laser = Laser::new(100.0, 1e-3, 1e-6, 0.03, 5.0).unwrap();
        assert_eq!(laser.curing_time(), 30.0);
        assert_eq!(laser.end_time(), 35.0);
        assert!((laser.intensity(0.01, 10.0) - 100.0).abs() < 1e-12);
        assert!((laser.intensity(0.011, 10.0) - 100.0 * (-1.0f64).exp()).abs() < 1e-10);
        assert_eq!(laser.intensity(0.03, 30.5), 0.0);
        assert!(Laser::new(100.0, 0.0, 1e-6, 0.03, 0.0).is_err());
        assert!(Laser::new(-1.0, 1e-3, 1e-6, 0.03, 0.0).is_err());
    }
}
