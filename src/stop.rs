//! SIGINT and SIGTERM as a request to stop a render: the render finishes its current block,
//! writes its checkpoint and the image of the samples done, and the process exits 128 + the
//! signal's number (130, 143), as a shell reports a process the signal ended. A second signal
//! ends the process at once with the same code.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

use signal_hook::consts::{SIGINT, SIGTERM};

use crate::error::{Error, Result};

/// The signals a render answers by stopping cleanly.
pub const SIGNALS: [i32; 2] = [SIGINT, SIGTERM];

/// Whether a stop was asked for, and by which signal.
#[derive(Clone)]
pub struct StopRequest {
    asked: Arc<AtomicBool>,
    signal: Arc<AtomicUsize>,
    /// Asked between blocks whether to stop (a host's own interrupt check), with no handler installed.
    poll: Option<Arc<dyn Fn() -> bool + Send + Sync>>,
}

impl StopRequest {
    /// Handles SIGINT and SIGTERM from now on (for the rest of the process).
    pub fn install() -> Result<Self> {
        let stop = StopRequest::never();
        for sig in SIGNALS {
            let fail = |e: std::io::Error| Error::internal(format!("cannot handle signal {sig}: {e}"));
            // Registered first, so that it sees the flag as the previous signal left it.
            signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&stop.asked)).map_err(fail)?;
            signal_hook::flag::register_usize(sig, Arc::clone(&stop.signal), sig as usize).map_err(fail)?;
            signal_hook::flag::register(sig, Arc::clone(&stop.asked)).map_err(fail)?;
        }
        Ok(stop)
    }

    /// A request that no signal sets (for callers without signal handling).
    pub fn never() -> Self {
        StopRequest { asked: Arc::new(AtomicBool::new(false)), signal: Arc::new(AtomicUsize::new(0)), poll: None }
    }

    /// A request that `poll` makes when it returns true (as a SIGINT would), asked as the render
    /// checks between blocks: for a host such as Python that handles its signals itself.
    pub fn polling(poll: impl Fn() -> bool + Send + Sync + 'static) -> Self {
        StopRequest { poll: Some(Arc::new(poll)), ..StopRequest::never() }
    }

    /// The signal that asked to stop, if one has.
    pub fn signal(&self) -> Option<i32> {
        if !self.asked.load(Ordering::SeqCst) {
            if !self.poll.as_ref().is_some_and(|p| p()) {
                return None;
            }
            self.signal.store(SIGINT as usize, Ordering::SeqCst);
            self.asked.store(true, Ordering::SeqCst);
        }
        Some(self.signal.load(Ordering::SeqCst) as i32).filter(|&s| s != 0)
    }
}

/// "SIGINT", "SIGTERM" or "signal N".
pub fn name(signal: i32) -> String {
    match signal {
        SIGINT => "SIGINT".into(),
        SIGTERM => "SIGTERM".into(),
        n => format!("signal {n}"),
    }
}
