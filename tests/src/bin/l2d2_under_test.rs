//! The `l2d2` command line, built inside the test crate for the end-to-end tests.

fn main() -> std::process::ExitCode {
    l2d2::cli::main()
}
