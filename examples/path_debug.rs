//! Development aid: why a path's warm start fails. `path_debug DIR INDEX`.
use preselect::solve::{SolveOptions, Solver};
fn main() {
    let mut a = std::env::args().skip(1);
    let dir = a.next().unwrap();
    let idx: usize = a.next().unwrap().parse().unwrap();
    let solver = Solver::from_run(dir.as_ref(), SolveOptions::default()).unwrap();
    let path = solver.scenario().path.clone();
    let p = solver.solve_path(&path, 0.5).unwrap();
    let prev = &p.points[idx - 1].solution;
    let cur = &p.points[idx].solution;
    println!("prev {:?} pose {:?}", prev.target, prev.pose);
    println!(
        "cur {:?} {} {:?} pose {:?}",
        cur.target, cur.status, cur.method, cur.pose
    );
    let c = solver.checker();
    let e = preselect::arm::end_point(&solver.scenario().arm.links, &prev.pose);
    println!("prev end {e:?} viol {:?}", c.violations(&prev.pose));
    let mut b = prev.pose.clone();
    for k in 1..=20 {
        let t = k as f64 / 20.0;
        let via = [
            prev.target[0] + t * (cur.target[0] - prev.target[0]),
            prev.target[1] + t * (cur.target[1] - prev.target[1]),
        ];
        let lo: Vec<f64> = solver.scenario().limits_rad().iter().map(|l| -l).collect();
        let hi = solver.scenario().limits_rad();
        b = preselect::arm::reach_within(
            &solver.scenario().arm.links,
            &lo,
            &hi,
            &b,
            via,
            1.0,
            1e-10,
            200,
        );
        let keys: Vec<String> = c.violations(&b).iter().map(|r| r.key()).collect();
        println!(
            "{t:.2} {:?} {:?}",
            keys,
            b.iter().map(|x| x.to_degrees().round()).collect::<Vec<_>>()
        );
    }
}
