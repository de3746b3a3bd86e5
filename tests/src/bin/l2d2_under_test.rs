//! The `l2d2` command line, built inside the test crate for the end-to-end tests.

fn main() -> std::process::ExitCode {
    let code = l2d2::cli::main();
    // For `run_bin_measured`: the process's own peak memory. The kernel's rusage of a child
    // counts the parent's memory at spawn too (the test process, often hundreds of MiB), so the
    // child reads its own high-water mark, which exec started afresh.
    if let Some(path) = std::env::var_os(l2d2_tests::PEAK_FILE_ENV)
        && let Some(kib) = l2d2_tests::peak_rss_kib()
    {
        let _ = std::fs::write(path, kib.to_string());
    }
    code
}
