//! Long calls: the library works on a thread of its own while the calling thread, GIL
//! released, waits for it. Every 50 ms the waiting thread takes the GIL to hand progress
//! events to Python (tqdm or plain lines, all on the calling thread) and to look for a
//! signal. A Ctrl-C asks the library to stop (`Progress::cancelled`); it does within a
//! fraction of a second, its work is dropped, and the call raises `KeyboardInterrupt`.

use preselect::progress::Progress;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// How often the waiting thread looks at signals and progress.
const POLL: Duration = Duration::from_millis(50);

/// What the library reported, carried to the calling thread.
enum Event {
    Start(String, String, u64),
    Advance(u64, String),
    Finish,
    Note(String),
    /// The work returned: the waiting thread stops at once rather than at its next poll.
    Done,
}

/// The library's [`Progress`] for a Python call: events into a channel, and the stop flag.
struct Channel {
    tx: Mutex<Sender<Event>>,
    /// Whether progress events are wanted (a reporter was given).
    report: bool,
    cancel: Arc<AtomicBool>,
}

impl Channel {
    fn send(&self, e: Event) {
        if self.report || matches!(e, Event::Done) {
            let _ = self.tx.lock().unwrap_or_else(|p| p.into_inner()).send(e);
        }
    }
}

impl Progress for Channel {
    fn start(&self, what: &str, unit: &str, len: u64) {
        self.send(Event::Start(what.into(), unit.into(), len));
    }
    fn advance(&self, done: u64, message: &str) {
        self.send(Event::Advance(done, message.into()));
    }
    fn finish(&self) {
        self.send(Event::Finish);
    }
    fn note(&self, line: &str) {
        self.send(Event::Note(line.into()));
    }
    fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// Runs `f` on a worker thread, GIL released, showing its progress on `sink` (a
/// `preselect._progress` reporter, or None for silence) and stopping it on Ctrl-C.
pub fn run<T: Send>(
    py: Python<'_>,
    sink: Option<Py<PyAny>>,
    f: impl FnOnce(&dyn Progress) -> T + Send,
) -> PyResult<T> {
    let (tx, rx) = channel();
    let cancel = Arc::new(AtomicBool::new(false));
    let channel = Channel {
        tx: Mutex::new(tx),
        report: sink.is_some(),
        cancel: cancel.clone(),
    };
    let (result, interrupted) = py.detach(move || {
        std::thread::scope(|scope| {
            let worker = scope.spawn(|| {
                let out = f(&channel);
                channel.send(Event::Done);
                out
            });
            let interrupted = wait(&rx, sink.as_ref(), &cancel, || worker.is_finished());
            (worker.join(), interrupted)
        })
    });
    if let Some(e) = interrupted {
        return Err(e);
    }
    result.map_err(|_| {
        PyRuntimeError::new_err("preselect: the work panicked (a bug; please report it)")
    })
}

/// Until `done`, hands events to `sink` and looks for signals; the first error a signal
/// handler raised (KeyboardInterrupt) is kept and the work asked to stop.
fn wait(
    rx: &Receiver<Event>,
    sink: Option<&Py<PyAny>>,
    cancel: &AtomicBool,
    done: impl Fn() -> bool,
) -> Option<PyErr> {
    let mut interrupted = None;
    loop {
        // A timeout: nothing to hand on (a worker that panicked sends no Done; `done` says).
        let first = rx.recv_timeout(POLL).ok();
        let mut events: Vec<Event> = first.into_iter().chain(rx.try_iter()).collect();
        let returned = events.iter().any(|e| matches!(e, Event::Done));
        events.retain(|e| !matches!(e, Event::Done));
        // A worker that panicked sends no Done.
        let finished = returned || done();
        Python::attach(|py| {
            if let Some(sink) = sink {
                for e in events {
                    // A reporter that fails must not end the work: its error is shown once.
                    if let Err(err) = deliver(py, sink, e) {
                        err.print(py);
                    }
                }
            }
            if interrupted.is_none()
                && let Err(e) = py.check_signals()
            {
                cancel.store(true, Ordering::Relaxed);
                interrupted = Some(e);
            }
        });
        if finished {
            return interrupted;
        }
    }
}

fn deliver(py: Python<'_>, sink: &Py<PyAny>, e: Event) -> PyResult<()> {
    let sink = sink.bind(py);
    match e {
        Event::Start(what, unit, len) => sink.call_method1("start", (what, unit, len)),
        Event::Advance(done, message) => sink.call_method1("advance", (done, message)),
        Event::Finish => sink.call_method0("finish"),
        Event::Note(line) => sink.call_method1("note", (line,)),
        Event::Done => return Ok(()),
    }
    .map(|_| ())
}

/// The reporter for `progress=`: False/None for none, True for `preselect._progress`'s
/// default (tqdm if installed, else lines on stderr), or any object with its four methods.
pub fn sink(py: Python<'_>, progress: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Py<PyAny>>> {
    match progress {
        None => Ok(None),
        Some(p) if p.is_none() => Ok(None),
        Some(p) if p.is_instance_of::<pyo3::types::PyBool>() => {
            if p.is_truthy()? {
                let module = py.import("preselect._progress")?;
                Ok(Some(module.call_method0("default")?.unbind()))
            } else {
                Ok(None)
            }
        }
        Some(p) => Ok(Some(p.clone().unbind())),
    }
}
