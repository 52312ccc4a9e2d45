//! Development aid: the network's own joint steps along its scenario's path, and what its
//! poses break. `net_steps DIR`.
use preselect::solve::{SolveOptions, Solver, densify};
fn main() {
    let dir = std::env::args().nth(1).unwrap();
    let solver = Solver::from_run(dir.as_ref(), SolveOptions::default()).unwrap();
    let path = solver.scenario().path.clone();
    let pts = densify(&path, 0.5);
    let mut prev: Option<Vec<f64>> = None;
    for (i, (seg, t)) in pts.iter().enumerate() {
        let b = solver.network_pose(*t);
        let step = prev.as_ref().map_or(0.0, |p| {
            p.iter()
                .zip(&b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
                .to_degrees()
        });
        let v: Vec<String> = solver
            .checker()
            .violations(&b)
            .iter()
            .map(|r| r.key())
            .collect();
        if step > 1.5 || !v.is_empty() {
            println!(
                "{i} seg {seg} ({:.2},{:.2}) step {step:.2} {:?} {:?}",
                t[0],
                t[1],
                v,
                b.iter().map(|x| x.to_degrees().round()).collect::<Vec<_>>()
            );
        }
        prev = Some(b);
    }
}
