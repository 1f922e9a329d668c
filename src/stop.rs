//! Stopping long work cleanly on SIGINT or SIGTERM.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

/// A request to stop, shared with the signal handlers. Long work checks it between units (an
/// image of a batch, a run of a benchmark), finishes the unit under way and stops.
#[derive(Debug, Clone, Default)]
pub struct Stop {
    signal: Arc<AtomicUsize>,
    requested: Arc<AtomicBool>,
}

impl Stop {
    /// A stop that SIGINT or SIGTERM requests. A second signal ends the process at once (exit
    /// status 128 + the signal number), for work whose current unit takes too long.
    pub fn on_signals() -> std::io::Result<Stop> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let stop = Stop::default();
        for signal in [SIGINT, SIGTERM] {
            // The order matters: the shutdown checks the flag before this signal sets it.
            signal_hook::flag::register_conditional_shutdown(
                signal,
                128 + signal,
                Arc::clone(&stop.requested),
            )?;
            // And the number is stored before the flag, so a raised flag always has one.
            let number = usize::try_from(signal).unwrap_or_default();
            signal_hook::flag::register_usize(signal, Arc::clone(&stop.signal), number)?;
            signal_hook::flag::register(signal, Arc::clone(&stop.requested))?;
        }
        Ok(stop)
    }

    /// The flag the signals raise, for loops that poll it.
    pub fn flag(&self) -> &AtomicBool {
        &self.requested
    }

    /// The signal number that asked to stop, if any.
    pub fn requested(&self) -> Option<i32> {
        let signal = self.signal.load(Ordering::Relaxed);
        self.requested
            .load(Ordering::Relaxed)
            .then(|| i32::try_from(signal).unwrap_or_default())
    }
}
