//! `mpcgen` binary: see `mpcgen --help` and `mpcgen::cli`.

fn main() -> std::process::ExitCode {
    std::process::ExitCode::from(mpcgen::cli::main(std::env::args_os()))
}
