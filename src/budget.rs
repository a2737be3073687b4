//! The budget of one sample: at most `max_steps` time steps (summed over every time loop
//! of the sample: heat steps, load or temperature steps, beam sub-steps, cure macro steps)
//! and at most `max_seconds` of wall time. A scene that ran over it fails with a reason
//! naming the limit and the key that sets it, instead of running for hours or filling the
//! memory (a heat history holds one nodal field per step, so bounding the steps bounds it).
//!
//! The budget is per thread: a dataset runs each sample on one rayon thread, so the loops
//! deep inside a scene see their sample's budget without it being passed through every
//! signature. Work a scene fans out to other threads carries it along with [`within`].
//! Outside [`run`] nothing is limited.

use std::cell::RefCell;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// The limits and the names of the settings that set them (a campaign key or a flag),
/// for the messages.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    pub max_steps: u64,
    pub max_seconds: f64,
    pub steps_key: &'static str,
    pub seconds_key: &'static str,
}

/// Generous: far above any sample of the shipped configs (hundreds to a few thousand
/// steps, seconds), low enough that a runaway input stops within the hour.
pub const DEFAULT_MAX_STEPS: u64 = 100_000;
pub const DEFAULT_MAX_SECONDS: f64 = 3600.0;
/// Upper ends of the settings' ranges.
pub const MAX_STEPS_LIMIT: u64 = 1_000_000_000;
pub const MAX_SECONDS_LIMIT: f64 = 1e7;

impl Limits {
    pub fn new(steps_key: &'static str, seconds_key: &'static str) -> Self {
        Self { max_steps: DEFAULT_MAX_STEPS, max_seconds: DEFAULT_MAX_SECONDS, steps_key, seconds_key }
    }

    /// The message of a sample whose up-front step count is too large, `used` the steps
    /// the sample has already taken.
    pub fn planned_message(&self, planned: f64, used: f64, what: &str) -> String {
        let with =
            if used > 0.0 { format!("; with the {used} this sample has already taken that is") } else { ",".into() };
        format!(
            "budget exceeded: {what} needs {planned:.4e} time steps{with} more than the {} allowed per sample (key `{}` = {})",
            self.max_steps, self.steps_key, self.max_steps
        )
    }
}

struct Shared {
    limits: Limits,
    start: Instant,
    steps: AtomicU64,
    /// Calls since the clock was last read (reading it every call would cost more than
    /// the kinetics steps that call it).
    polls: AtomicU64,
    exceeded: Mutex<Option<String>>,
}

impl Shared {
    fn trip(&self, why: String) -> String {
        if let Ok(mut e) = self.exceeded.lock() {
            e.get_or_insert_with(|| why.clone());
        }
        why
    }

    fn check_time(&self) -> Result<(), String> {
        let s = self.start.elapsed().as_secs_f64();
        if s > self.limits.max_seconds {
            return Err(self.trip(format!(
                "budget exceeded: wall time above the {} s allowed per sample (key `{}` = {})",
                self.limits.max_seconds, self.limits.seconds_key, self.limits.max_seconds
            )));
        }
        Ok(())
    }
}

/// The budget of the sample running on this thread, to hand to work on other threads.
#[derive(Clone)]
pub struct Handle(Option<Arc<Shared>>);

thread_local! {
    static CURRENT: RefCell<Option<Arc<Shared>>> = const { RefCell::new(None) };
}

fn with_current<R>(f: impl FnOnce(&Shared) -> R) -> Option<R> {
    CURRENT.with(|c| c.borrow().as_ref().map(|s| f(s)))
}

/// Runs `f` under a fresh budget; returns its result and, when the budget was exceeded,
/// the reason (the first limit that was hit).
pub fn run<R>(limits: Limits, f: impl FnOnce() -> R) -> (R, Option<String>) {
    let shared = Arc::new(Shared {
        limits,
        start: Instant::now(),
        steps: AtomicU64::new(0),
        polls: AtomicU64::new(0),
        exceeded: Mutex::new(None),
    });
    let r = within(&Handle(Some(shared.clone())), f);
    let why = shared.exceeded.lock().ok().and_then(|e| e.clone());
    (r, why)
}

/// The budget of this thread (none outside [`run`]).
pub fn current() -> Handle {
    Handle(CURRENT.with(|c| c.borrow().clone()))
}

/// Runs `f` on this thread under `budget` (e.g. inside a parallel iterator), restoring
/// this thread's own budget afterwards: a rayon thread that steals another sample's work
/// while it waits keeps the two apart.
pub fn within<R>(budget: &Handle, f: impl FnOnce() -> R) -> R {
    struct Restore(Option<Arc<Shared>>);
    impl Drop for Restore {
        fn drop(&mut self) {
            let prev = self.0.take();
            CURRENT.with(|c| *c.borrow_mut() = prev);
        }
    }
    let prev = CURRENT.with(|c| std::mem::replace(&mut *c.borrow_mut(), budget.0.clone()));
    let _restore = Restore(prev);
    f()
}

/// Counts `n` time steps and checks both limits.
pub fn step(n: u64) -> Result<(), String> {
    with_current(|s| {
        let total = s.steps.fetch_add(n, Ordering::Relaxed) + n;
        if total > s.limits.max_steps {
            return Err(s.trip(format!(
                "budget exceeded: more than the {} time steps allowed per sample (key `{}` = {})",
                s.limits.max_steps, s.limits.steps_key, s.limits.max_steps
            )));
        }
        s.check_time()
    })
    .unwrap_or(Ok(()))
}

/// Checks the wall-time limit from an inner loop (a kinetics integrator's own steps),
/// reading the clock on every 256th call.
pub fn poll() -> Result<(), String> {
    with_current(|s| if s.polls.fetch_add(1, Ordering::Relaxed) % 256 == 0 { s.check_time() } else { Ok(()) })
        .unwrap_or(Ok(()))
}

/// Checks, before a loop allocates anything, that the `planned` steps it will take fit
/// the step limit (`what`: which setting makes them, e.g. "heating.dt = 1e-9 s").
pub fn plan(planned: f64, what: &str) -> Result<(), String> {
    with_current(|s| {
        let used = s.steps.load(Ordering::Relaxed) as f64;
        // Written so that a NaN count (a NaN parameter) is refused too.
        let fits = used + planned <= s.limits.max_steps as f64;
        if !fits {
            return Err(s.trip(s.limits.planned_message(planned, used, what)));
        }
        Ok(())
    })
    .unwrap_or(Ok(()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits(max_steps: u64) -> Limits {
        Limits { max_steps, ..Limits::new("campaign.max_steps", "campaign.max_sample_seconds") }
    }

    #[test]
    fn steps_over_the_limit_trip_once_and_name_the_key() {
        let (r, why) = run(limits(10), || (0..20).map(|_| step(1)).filter(|r| r.is_err()).count());
        assert_eq!(r, 10);
        let why = why.unwrap();
        assert!(why.contains("10 time steps") && why.contains("`campaign.max_steps` = 10"), "{why}");
        // Outside a budget nothing is limited; the thread's budget is gone.
        assert!(step(1_000_000_000).is_ok() && plan(1e300, "x").is_ok());
    }

    #[test]
    fn plans_and_wall_time_are_checked() {
        let (r, why) = run(limits(100), || (plan(100.0, "a"), plan(101.0, "heating.dt = 1 s")));
        assert!(r.0.is_ok() && r.1.is_err());
        assert!(why.unwrap().contains("heating.dt = 1 s needs 1.0100e2 time steps"));
        let l = Limits { max_seconds: 0.0, ..limits(100) };
        let (r, why) = run(l, || {
            std::thread::sleep(std::time::Duration::from_millis(2));
            step(1)
        });
        assert!(r.is_err() && why.unwrap().contains("key `campaign.max_sample_seconds` = 0"));
    }

    /// A plan made after some steps says how many were taken: its own count alone fits.
    #[test]
    fn a_later_plan_counts_the_steps_already_taken() {
        let (r, why) = run(limits(100), || {
            step(50).unwrap();
            plan(60.0, "layer 2")
        });
        assert!(r.is_err());
        let why = why.unwrap();
        assert!(why.contains("layer 2 needs 6.0000e1 time steps; with the 50 this sample has already taken"), "{why}");
    }

    #[test]
    fn work_on_another_thread_counts_against_the_sample_it_was_handed() {
        let (_, why) = run(limits(5), || {
            let h = current();
            std::thread::spawn(move || within(&h, || step(6))).join().unwrap()
        });
        assert!(why.is_some());
    }
}
