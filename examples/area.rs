//! The solver over a run folder's covered area (what `run`'s area section measures), for
//! a run made earlier: `cargo run --release --example area -- DIR [TARGETS]`.

use preselect::solve::area::{AreaOptions, measure};
use preselect::solve::{SolveOptions, Solver};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = args.next().ok_or("usage: area DIR [TARGETS]")?;
    let targets = args.next().map_or(Ok(2000), |t| t.parse())?;
    let solver = Solver::from_run(dir.as_ref(), SolveOptions::default())?;
    let report = measure(
        &solver,
        &AreaOptions {
            targets,
            ..AreaOptions::default()
        },
    );
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}
