//! The `preselect` command line: parse, validate into a config, call the library (see
//! [`cli`]).

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
