//! `Progress::cancelled` (the Python package's Ctrl-C): generation, training and `run` stop
//! at their next round or epoch with their `Cancelled` error, and `run` leaves no report.

use preselect::experiment::{self, RunError, RunOptions};
use preselect::generate::{self, GenerateError};
use preselect::nn::runs::{RunPlan, train_runs};
use preselect::nn::{History, Method, Mlp, NnError, Scaling};
use preselect::progress::{Progress, Stage};
use preselect::sampling::{Backend, BackendChoice};
use preselect::scenario::builtin;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Asks the work to stop once `after` advances were reported, or when `stage` begins.
struct StopAfter {
    after: u64,
    stage: Option<Stage>,
    seen: AtomicU64,
    stop: AtomicBool,
    /// Advances reported after the stop was asked for.
    late: AtomicU64,
    stages: Mutex<Vec<Stage>>,
}

impl StopAfter {
    fn new(after: u64, stage: Option<Stage>) -> Self {
        Self {
            after,
            stage,
            seen: AtomicU64::new(0),
            stop: AtomicBool::new(false),
            late: AtomicU64::new(0),
            stages: Mutex::new(Vec::new()),
        }
    }
}

impl Progress for StopAfter {
    fn stage(&self, stage: Stage, _what: &str) {
        self.stages.lock().unwrap().push(stage);
        if Some(stage) == self.stage {
            self.stop.store(true, Ordering::Relaxed);
        }
    }
    fn advance(&self, _done: u64, _message: &str) {
        if self.stop.load(Ordering::Relaxed) {
            self.late.fetch_add(1, Ordering::Relaxed);
        }
        if self.seen.fetch_add(1, Ordering::Relaxed) + 1 >= self.after && self.stage.is_none() {
            self.stop.store(true, Ordering::Relaxed);
        }
    }
    fn cancelled(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

fn cpu() -> Backend {
    Backend::choose(BackendChoice::Cpu, 0, &preselect::progress::Silent).unwrap()
}

#[test]
fn generation_stops_at_the_next_round() {
    let s = builtin("obstacle-refined").unwrap();
    let p = StopAfter::new(2, None);
    let r = generate::generate(&s, &mut cpu(), &p);
    assert!(matches!(r, Err(GenerateError::Cancelled)), "{:?}", r.err());
    assert_eq!(
        p.late.load(Ordering::Relaxed),
        0,
        "no round filed after the stop"
    );
    // Two rounds filed of the hundreds a whole generation takes.
    assert_eq!(p.seen.load(Ordering::Relaxed), 2);
}

#[test]
fn training_stops_at_the_next_epoch() {
    let data = preselect::nn::data::synthetic(300, &[25.0; 7], 5);
    let plan = RunPlan {
        method: Method::Lm,
        runs: 3,
        hidden: 8,
        seed: 1,
        epochs: 1000,
        validation: false,
        position: None,
    };
    let p = StopAfter::new(5, None);
    let mut history = History::new();
    let mut finished = 0;
    let r = train_runs(&data, &plan, &mut history, &p, &mut |_| finished += 1);
    assert!(matches!(r, Err(NnError::Cancelled)), "{:?}", r.err());
    assert_eq!(finished, 0, "no run reported finished");
    // Epochs 0..=4 were reported; the stop is seen before the sixth step.
    assert_eq!(p.seen.load(Ordering::Relaxed), 5);
}

#[test]
fn run_stops_between_stages_and_writes_no_report() {
    let s = builtin("obstacle").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let o = RunOptions {
        methods: vec![Method::Br],
        runs: 1,
        ..RunOptions::default()
    };
    let p = StopAfter::new(u64::MAX, Some(Stage::Training));
    let r = experiment::run(&s, &mut cpu(), &o, dir.path(), &p);
    assert!(
        matches!(
            r,
            Err(RunError::Nn(NnError::Cancelled) | RunError::Cancelled)
        ),
        "{:?}",
        r.err()
    );
    assert!(!dir.path().join("report.md").exists());
    assert!(!dir.path().join("best-br.json").exists());
    assert_eq!(
        *p.stages.lock().unwrap(),
        [Stage::Generation, Stage::Training]
    );
}

#[test]
fn predict_into_and_pose_into_agree_with_predict_bit_for_bit() {
    let scaling = |lo: f64, hi: f64, n| Scaling {
        min: vec![lo; n],
        max: vec![hi; n],
    };
    let net = Mlp::nguyen_widrow(19, scaling(-90.0, 90.0, 2), scaling(-3.0, 3.0, 7), 4);
    let limits = [0.5; 7];
    let mut out = [0.0; 7];
    for i in 0..500 {
        let p = [-90.0 + 0.37 * i as f64, 20.0 + 0.2 * i as f64];
        net.predict_into(p, &mut out);
        let reference = reference_predict(&net, p);
        assert_eq!(out.to_vec(), reference, "at {p:?}");
        net.pose_into(p, &limits, &mut out);
        let held: Vec<f64> = reference.iter().map(|b| b.clamp(-0.5, 0.5)).collect();
        assert_eq!(out.to_vec(), held);
        assert_eq!(net.predict(p), reference);
    }
}

/// The MLP written out here: scaled input, tansig hidden layer, linear output, unscaled.
fn reference_predict(net: &Mlp, p: [f64; 2]) -> Vec<f64> {
    let u = [
        net.input_scaling.scale(0, p[0]),
        net.input_scaling.scale(1, p[1]),
    ];
    let hidden: Vec<f64> = (0..net.hidden())
        .map(|j| {
            preselect::nn::mlp::tansig(net.w1[(j, 0)] * u[0] + net.w1[(j, 1)] * u[1] + net.b1[j])
        })
        .collect();
    (0..net.outputs())
        .map(|k| {
            let y = (0..net.hidden()).fold(net.b2[k], |acc, j| acc + net.w2[(k, j)] * hidden[j]);
            net.output_scaling.unscale(k, y)
        })
        .collect()
}

/// Asks the work to stop 0.3 s after the first progress bar finishes (generation's
/// sampling: by then the smoothing has begun), and counts the bars started after that.
#[derive(Default)]
struct StopInSmoothing {
    stop: std::sync::Arc<AtomicBool>,
    started_after: AtomicU64,
    at: std::sync::Arc<Mutex<Option<std::time::Instant>>>,
    timer: Mutex<Option<std::thread::JoinHandle<()>>>,
}

impl Progress for StopInSmoothing {
    fn start(&self, _what: &str, _unit: &str, _len: u64) {
        if self.stop.load(Ordering::Relaxed) {
            self.started_after.fetch_add(1, Ordering::Relaxed);
        }
    }
    fn finish(&self) {
        let mut timer = self.timer.lock().unwrap();
        if timer.is_none() {
            let (stop, at) = (self.stop.clone(), self.at.clone());
            *timer = Some(std::thread::spawn(move || {
                std::thread::sleep(std::time::Duration::from_millis(300));
                *at.lock().unwrap() = Some(std::time::Instant::now());
                stop.store(true, Ordering::Relaxed);
            }));
        }
    }
    fn cancelled(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

/// Stopped inside the smoothing, generation ends with its Cancelled error, not with a
/// half-smoothed result taken for a whole one, and starts no refinement round. The passes
/// look at the stop once per tile: wrap's start choice, smoothing and chain take about 5 s
/// here and draw no bar, and before they looked the Python package's Ctrl-C waited for them
/// (1.6 s on obstacle; here 2.5 s after the stop). Now they end at once (18 ms measured;
/// the bound is loose for a loaded machine).
#[test]
fn generation_stops_inside_the_smoothing() {
    let s = builtin("wrap").unwrap();
    let p = StopInSmoothing::default();
    let r = generate::generate(&s, &mut cpu(), &p);
    let returned = std::time::Instant::now();
    if let Some(t) = p.timer.lock().unwrap().take() {
        t.join().unwrap();
    }
    let at = p.at.lock().unwrap().expect("stopped before the end");
    assert!(matches!(r, Err(GenerateError::Cancelled)), "{:?}", r.err());
    assert_eq!(p.started_after.load(Ordering::Relaxed), 0);
    let after = returned.saturating_duration_since(at);
    eprintln!("returned {after:?} after the stop");
    assert!(after.as_secs_f64() < 0.5, "{after:?} after the stop");
}
