//! Where a sample's wall time goes: a per-thread clock split by phase (assembly,
//! symbolic and numeric factorization, triangular solves, heat, light, kinetics,
//! writing). A phase entered while another is open is counted in the outer one (heat
//! owns its own factorization, light its FE solve), so the split adds up to the total.
//! The cost is two clock reads per phase entry; `morphgen bench` reads it per sample.

use std::cell::Cell;
use std::time::Instant;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Assembly,
    Symbolic,
    Factorization,
    Solve,
    Heat,
    Light,
    Kinetics,
    Write,
}

pub const PHASES: [Phase; 8] = [
    Phase::Assembly,
    Phase::Symbolic,
    Phase::Factorization,
    Phase::Solve,
    Phase::Heat,
    Phase::Light,
    Phase::Kinetics,
    Phase::Write,
];

impl Phase {
    pub fn name(self) -> &'static str {
        match self {
            Phase::Assembly => "assembly",
            Phase::Symbolic => "symbolic",
            Phase::Factorization => "factorization",
            Phase::Solve => "solves",
            Phase::Heat => "heat",
            Phase::Light => "light",
            Phase::Kinetics => "kinetics",
            Phase::Write => "write",
        }
    }
}

thread_local! {
    static SECONDS: Cell<[f64; 8]> = const { Cell::new([0.0; 8]) };
    static OPEN: Cell<bool> = const { Cell::new(false) };
}

/// Times the enclosing block as `phase` unless a phase is already open on this thread.
#[must_use]
pub struct Scope {
    phase: Option<(Phase, Instant)>,
}

pub fn scope(phase: Phase) -> Scope {
    if OPEN.with(|o| o.replace(true)) { Scope { phase: None } } else { Scope { phase: Some((phase, Instant::now())) } }
}

impl Drop for Scope {
    fn drop(&mut self) {
        if let Some((p, t0)) = self.phase {
            let dt = t0.elapsed().as_secs_f64();
            SECONDS.with(|s| {
                let mut v = s.get();
                v[p as usize] += dt;
                s.set(v);
            });
            OPEN.with(|o| o.set(false));
        }
    }
}

/// Seconds per phase on this thread since the last reset.
pub fn take() -> [f64; 8] {
    SECONDS.with(|s| s.replace([0.0; 8]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_phases_count_in_the_outer_one() {
        let _ = take();
        {
            let _heat = scope(Phase::Heat);
            let _lu = scope(Phase::Factorization);
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        {
            let _a = scope(Phase::Assembly);
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        let t = take();
        assert!(t[Phase::Heat as usize] >= 0.005, "{t:?}");
        assert_eq!(t[Phase::Factorization as usize], 0.0);
        assert!(t[Phase::Assembly as usize] >= 0.002);
        assert_eq!(take(), [0.0; 8], "take resets");
    }
}
