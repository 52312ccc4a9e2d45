//! Development aid: the targets of the area draw the solver does not solve, with what the
//! restart baseline does there. `cargo run --release --example area_fail -- DIR`.

use preselect::solve::area::random_targets;
use preselect::solve::{SolveOptions, Solver, baseline};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args().nth(1).ok_or("usage: area_fail DIR")?;
    let solver = Solver::from_run(dir.as_ref(), SolveOptions::default())?;
    for t in random_targets(&solver, 2000, 1) {
        let s = solver.solve_one(t);
        if s.is_success() {
            continue;
        }
        let b = baseline::restarts(&solver, t, 200, 1);
        let keys: Vec<String> = s.violations.iter().map(|r| r.key()).collect();
        println!(
            "({:.3}, {:.3}) {} {:?} {:?} iterations {}; 200 restarts: {}",
            t[0], t[1], s.status, s.method, keys, s.iterations, b.success
        );
    }
    Ok(())
}
