//! The sampling commands and the small ones: each builds its config, takes its output
//! folder, calls the library and prints.

use super::args::{BenchArgs, GenerateArgs, RunArgs, ViewArgs};
use super::exit::{BadInput, Exit};
use super::interrupt::Output;
use super::progress::Bars;
use super::{config, print};
use anyhow::{Context, Result};
use preselect::progress::Progress;
use preselect::sampling::Backend;
use preselect::scenario::{
    AnyScenario, BUILTIN_NAMES, SPATIAL_BUILTIN_NAMES, builtin, spatial_builtin,
};
use preselect::{dataset, experiment, io};
use std::path::Path;
use std::time::Instant;

/// The output folder of `run`, `generate` and `train`: resolved (a link followed once),
/// refused unless it may be replaced, locked, and staged before any work.
pub fn replaced_output(out: &Path) -> Result<Output> {
    let target = io::resolve_out(out)?;
    io::check_replaceable(&target)?;
    Ok(Output::begin(&target)?)
}

/// Says, once, that sampling continued on the CPU after the GPU failed.
fn note_fallback(backend: &mut Backend, progress: &dyn Progress) {
    if let Some(why) = backend.take_fallback() {
        progress.note(&format!("warning: {why}; continued on the CPU"));
    }
}

pub fn run(a: &RunArgs) -> Result<Exit> {
    let c = config::run(a)?;
    let progress = Bars::new(c.sampling.quiet);
    let output = replaced_output(&c.out)?;
    let s = &c.sampling.scenario;
    let mut backend = Backend::choose(c.sampling.backend, c.sampling.threads, &progress)?;
    let started = Instant::now();
    let o = experiment::run(s, &mut backend, &c.options, output.dir(), &progress)?;
    note_fallback(&mut backend, &progress);
    output
        .commit()
        .with_context(|| format!("replacing {}", c.out.display()))?;
    print::generation(&o.generated, s);
    print::run(&o, &c.out, started.elapsed().as_secs_f64());
    Ok(Exit::Done)
}

pub fn generate(a: &GenerateArgs) -> Result<Exit> {
    let c = config::generate(a)?;
    let progress = Bars::new(c.sampling.quiet);
    let output = replaced_output(&c.out)?;
    let s = &c.sampling.scenario;
    let mut backend = Backend::choose(c.sampling.backend, c.sampling.threads, &progress)?;
    let g = preselect::generate::generate(s, &mut backend, &progress)?;
    note_fallback(&mut backend, &progress);
    if let Some(line) = backend.report() {
        progress.note(&line);
    }
    let files = dataset::write_all(output.dir(), &g, s)
        .with_context(|| format!("writing {}", c.out.display()))?;
    output
        .commit()
        .with_context(|| format!("replacing {}", c.out.display()))?;
    print::generation(&g, s);
    print::wrote(&c.out, &files);
    if c.require_full && !g.short_tiles().is_empty() {
        eprintln!(
            "error: {} active tiles have fewer than {} rows (--require-full)",
            g.short_tiles().len(),
            s.smoothing.keep
        );
        return Ok(Exit::ShortTiles);
    }
    Ok(Exit::Done)
}

pub fn bench(a: &BenchArgs) -> Result<Exit> {
    let c = config::bench(a)?;
    let progress = Bars::new(c.quiet);
    match &c.scenario {
        AnyScenario::Planar(s) => {
            let report = preselect::bench::bench(s, &c.options, &progress)?;
            print!("{}", report.table());
        }
        AnyScenario::Spatial(s) => {
            let report = preselect::bench::spatial::bench_spatial(s, &c.options);
            print!("{}", report.table());
        }
    }
    Ok(Exit::Done)
}

pub fn view(a: &ViewArgs) -> Result<Exit> {
    let page = preselect::viewer::page(&a.run_dir, a.out.as_deref())?;
    let in_place = io::file::is_in_place(&page.file);
    super::interrupt::write_file(&page.file, page.html.as_bytes()).map_err(|e| {
        preselect::viewer::ViewerError::Write {
            file: page.file.display().to_string(),
            reason: e.to_string(),
        }
    })?;
    page.record()?;
    // A page sent to stdout or a pipe is not followed by this line there.
    if in_place {
        eprintln!("wrote {}", page.file.display());
    } else {
        println!("wrote {}", page.file.display());
    }
    Ok(Exit::Done)
}

pub fn scenarios() -> Result<Exit> {
    for name in BUILTIN_NAMES {
        let s = builtin(name).expect("listed built-in");
        println!("{name:<18} {}", s.description);
    }
    for name in SPATIAL_BUILTIN_NAMES {
        let s = spatial_builtin(name).expect("listed built-in");
        println!("{name:<18} (spatial) {}", s.file.description);
    }
    Ok(Exit::Done)
}

pub fn show(name: &str) -> Result<Exit> {
    match AnyScenario::resolve(name)? {
        AnyScenario::Planar(s) => print!("{}", s.to_toml()),
        AnyScenario::Spatial(s) => print!("{}", s.to_toml()),
    }
    Ok(Exit::Done)
}

/// A folder `eval` can write into, found before any work.
pub fn writable(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| {
        BadInput(format!(
            "cannot create output folder {}: {e}",
            dir.display()
        ))
    })?;
    // A new file of an unpredictable name (removed on drop), never a planted link.
    tempfile::Builder::new()
        .prefix(".preselect-write-test.")
        .tempfile_in(dir)
        .map_err(|e| {
            BadInput(format!(
                "output folder {} is not writable: {e}",
                dir.display()
            ))
        })?;
    Ok(())
}
