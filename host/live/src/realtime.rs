//! The fixed-rate loop's clock: absolute deadlines on CLOCK_MONOTONIC, wake-up lateness
//! recorded in a fixed histogram (no allocation once made), and the real-time settings a
//! controller asks for (SCHED_FIFO, mlockall, CPU pinning), each reported as given or refused.

use nix::time::{clock_nanosleep, ClockId, ClockNanosleepFlags};
use std::time::Duration;

/// Lateness histogram resolution and range: 1 µs bins up to 20 ms; later wake-ups land in
/// the last bin (and in `max`).
const BINS: usize = 20_000;

/// Wake-up lateness statistics (how long after its deadline each tick woke).
#[derive(Clone)]
pub struct Jitter {
    bins: Box<[u32; BINS]>,
    count: u64,
    max_ns: u64,
    overruns: u64,
}

impl Default for Jitter {
    fn default() -> Self {
        Self {
            bins: Box::new([0; BINS]),
            count: 0,
            max_ns: 0,
            overruns: 0,
        }
    }
}

/// Jitter percentiles, microseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JitterReport {
    pub ticks: u64,
    pub p50_us: f64,
    pub p99_us: f64,
    pub p999_us: f64,
    pub max_us: f64,
    /// Ticks that woke after the following deadline had already passed.
    pub overruns: u64,
}

impl Jitter {
    pub fn record(&mut self, late_ns: u64, overrun: bool) {
        let bin = ((late_ns / 1000) as usize).min(BINS - 1);
        if let Some(b) = self.bins.get_mut(bin) {
            *b = b.saturating_add(1);
        }
        self.count += 1;
        self.max_ns = self.max_ns.max(late_ns);
        self.overruns += u64::from(overrun);
    }

    fn percentile(&self, q: f64) -> f64 {
        let want = ((self.count as f64) * q).ceil().max(1.0) as u64;
        let mut seen = 0u64;
        for (i, &n) in self.bins.iter().enumerate() {
            seen += u64::from(n);
            if seen >= want {
                // The bin's upper edge: a conservative figure.
                return (i + 1) as f64;
            }
        }
        self.max_ns as f64 / 1000.0
    }

    pub fn report(&self) -> JitterReport {
        JitterReport {
            ticks: self.count,
            p50_us: self.percentile(0.5),
            p99_us: self.percentile(0.99),
            p999_us: self.percentile(0.999),
            max_us: self.max_ns as f64 / 1000.0,
            overruns: self.overruns,
        }
    }
}

/// CLOCK_MONOTONIC now, nanoseconds.
pub fn now_ns() -> u64 {
    knack_shm::monotonic_ns()
}

/// Ticks at a fixed period on absolute deadlines: a late tick does not shift the ones after it.
pub struct RateClock {
    period_ns: u64,
    next_ns: u64,
    overran: bool,
    pub jitter: Jitter,
}

impl RateClock {
    /// The first deadline is one period from now.
    pub fn new(rate_hz: u32) -> Self {
        let period_ns = 1_000_000_000 / u64::from(rate_hz.max(1));
        Self {
            period_ns,
            next_ns: now_ns() + period_ns,
            overran: false,
            jitter: Jitter::default(),
        }
    }

    /// Sleeps until the next deadline, records how late the wake-up was, and moves the deadline
    /// one period on. Returns the wake-up time, ns.
    pub fn wait(&mut self) -> u64 {
        let deadline = self.next_ns;
        let spec = nix::sys::time::TimeSpec::from(Duration::from_nanos(deadline));
        // EINTR (a signal) just wakes early; the lateness below then reads 0 and the next tick
        // keeps its deadline.
        let _ = clock_nanosleep(
            ClockId::CLOCK_MONOTONIC,
            ClockNanosleepFlags::TIMER_ABSTIME,
            &spec,
        );
        let woke = now_ns();
        self.next_ns += self.period_ns;
        self.overran = woke >= self.next_ns;
        self.jitter
            .record(woke.saturating_sub(deadline), self.overran);
        woke
    }

    /// The last wake-up came after the following deadline had already passed.
    pub fn overran(&self) -> bool {
        self.overran
    }
}

/// Asks for what a hard real-time loop wants and says, per item, what it got.
pub fn realtime_setup(cpu: Option<usize>, priority: u8) -> Vec<String> {
    use nix::sys::mman::{mlockall, MlockAllFlags};
    let mut said = Vec::new();
    said.push(
        match mlockall(MlockAllFlags::MCL_CURRENT | MlockAllFlags::MCL_FUTURE) {
            Ok(()) => "mlockall: memory locked".to_string(),
            Err(e) => format!("mlockall: not permitted here ({e}); pages may fault"),
        },
    );
    said.push(fifo(priority));
    if let Some(cpu) = cpu {
        said.push(pin(cpu));
    }
    said
}

fn fifo(priority: u8) -> String {
    use thread_priority::{
        set_thread_priority_and_policy, thread_native_id, RealtimeThreadSchedulePolicy,
        ThreadPriority, ThreadSchedulePolicy,
    };
    let policy = ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo);
    let result = ThreadPriority::from_posix(thread_priority::ScheduleParams {
        sched_priority: i32::from(priority),
    });
    match set_thread_priority_and_policy(thread_native_id(), result, policy) {
        Ok(()) => format!("SCHED_FIFO: priority {priority}"),
        Err(e) => format!("SCHED_FIFO: not permitted here ({e:?}); running SCHED_OTHER"),
    }
}

fn pin(cpu: usize) -> String {
    use nix::sched::{sched_setaffinity, CpuSet};
    use nix::unistd::Pid;
    let mut set = CpuSet::new();
    match set
        .set(cpu)
        .and_then(|()| sched_setaffinity(Pid::from_raw(0), &set))
    {
        Ok(()) => format!("CPU pinning: CPU {cpu}"),
        Err(e) => format!("CPU pinning: CPU {cpu} refused ({e}); not pinned"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_come_from_the_histogram() {
        let mut j = Jitter::default();
        for i in 0..1000u64 {
            j.record(i * 1000 + 500, false);
        }
        j.record(50_000_000, true);
        let r = j.report();
        assert_eq!(r.ticks, 1001);
        assert_eq!(r.p50_us, 501.0);
        assert_eq!(r.p99_us, 991.0);
        assert_eq!(r.max_us, 50_000.0);
        assert_eq!(r.overruns, 1);
    }
}
