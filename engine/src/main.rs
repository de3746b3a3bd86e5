fn main() -> std::process::ExitCode {
    l2d2::cli::main()
}
