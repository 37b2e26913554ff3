//! Wall-clock and process CPU time of the phases of an apply. With one rank per process, the process CPU
//! time is the rank's: on a shared machine it counts the work a rank did, not the time it waited for a
//! core, which is what makes phase splits comparable under load. Time spent inside MPI is CPU time too
//! while the library polls (Open MPI busy-waits; `mpi_yield_when_idle` only yields the core).

use std::time::Instant;

/// Process CPU seconds (user + system, all threads) since an arbitrary origin; 0 where the platform has
/// no process CPU clock.
pub fn process_cpu_seconds() -> f64 {
    #[cfg(unix)]
    {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `clock_gettime` writes one `timespec` through the valid, exclusive pointer `&mut ts`
        // and reads nothing else; `CLOCK_PROCESS_CPUTIME_ID` is a clock every POSIX system provides. On
        // failure it returns -1 and leaves `ts` as initialised (0 s).
        let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
        if rc != 0 {
            return 0.0;
        }
        ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
    }
    #[cfg(not(unix))]
    {
        0.0
    }
}

/// The start of a timed phase: wall clock and process CPU clock.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Stamp {
    wall: Instant,
    cpu: f64,
}

impl Stamp {
    /// Now.
    #[inline]
    pub fn now() -> Self {
        Stamp {
            wall: Instant::now(),
            cpu: process_cpu_seconds(),
        }
    }

    /// `(wall, cpu)` seconds since the stamp.
    #[inline]
    pub fn elapsed(&self) -> (f64, f64) {
        (
            self.wall.elapsed().as_secs_f64(),
            process_cpu_seconds() - self.cpu,
        )
    }
}
