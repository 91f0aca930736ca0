//! [`Clock`]s for the [`LoopRunner`](super::LoopRunner): real time, or a
//! recorded run's timestamps.

use std::time::{Duration, Instant};

/// A clock the runner waits on. Times are s from the clock's start.
pub trait Clock {
    /// Blocks until `t` (or returns at once if it has passed) and returns
    /// the time it woke: the cycle's timestamp.
    fn wait_until(&mut self, t: f64) -> f64;
    /// The time now (for the length of a tick).
    fn now(&mut self) -> f64;
}

/// The monotonic clock, started when built. `wait_until` sleeps until
/// `spin` before the deadline, then spins: sleeping alone wakes up to a
/// scheduler tick late, spinning alone holds a core.
#[derive(Clone, Copy, Debug)]
pub struct RealClock {
    start: Instant,
    spin: Duration,
}

impl RealClock {
    /// A clock starting now that spins the last `spin` s before a deadline
    /// (200 µs is enough on an idle Linux machine).
    pub fn new(spin: f64) -> Self {
        Self {
            start: Instant::now(),
            spin: Duration::from_secs_f64(spin.max(0.0)),
        }
    }
}

impl Default for RealClock {
    /// Starts now and spins the last 200 µs.
    fn default() -> Self {
        Self::new(200e-6)
    }
}

impl Clock for RealClock {
    fn wait_until(&mut self, t: f64) -> f64 {
        let deadline = self.start + Duration::from_secs_f64(t.max(0.0));
        let now = Instant::now();
        if deadline > now + self.spin {
            std::thread::sleep(deadline - now - self.spin);
        }
        while Instant::now() < deadline {
            std::hint::spin_loop();
        }
        self.now()
    }

    fn now(&mut self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }
}

/// A recorded run's timestamps (s from its start), in order: `wait_until`
/// returns the next one (whatever the deadline), and `now` the last
/// returned (0 before the first: the run starts at 0). Past the end it
/// returns the deadline itself.
#[derive(Clone, Copy, Debug)]
pub struct ReplayClock<'a> {
    times: &'a [f64],
    next: usize,
    last: f64,
}

impl<'a> ReplayClock<'a> {
    /// Replays `times` (from [`LoopRunner::timestamps`](super::LoopRunner::timestamps)).
    pub fn new(times: &'a [f64]) -> Self {
        Self {
            times,
            next: 0,
            last: 0.0,
        }
    }
}

impl Clock for ReplayClock<'_> {
    fn wait_until(&mut self, t: f64) -> f64 {
        self.last = self.times.get(self.next).copied().unwrap_or(t);
        self.next += 1;
        self.last
    }

    fn now(&mut self) -> f64 {
        self.last
    }
}
