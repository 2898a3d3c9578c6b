use std::process::ExitCode;

fn main() -> ExitCode {
    fibermech::cli::main()
}
