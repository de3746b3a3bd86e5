//! The bad-input corpus (`tests/data/bad-inputs/cases.toml`): every case runs through the
//! binary and must end with its expected exit code and a message naming what was wrong; none
//! may panic (exit 101) or hang.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Corpus {
    case: Vec<Case>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    class: String,
    args: Vec<String>,
    exit: i32,
    stderr: String,
    #[serde(default = "default_timeout")]
    timeout_s: u64,
    #[serde(default)]
    stderr_max_bytes: Option<usize>,
    #[serde(default)]
    stdout_excludes: Option<String>,
}

fn default_timeout() -> u64 {
    60
}

struct Outcome {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    timed_out: bool,
}

/// Runs the binary with a deadline; output is read on threads so a chatty case cannot block.
fn run_with_timeout(args: &[String], timeout: Duration) -> Outcome {
    let mut child = Command::new(env!("CARGO_BIN_EXE_l2d2-under-test"))
        .args(args)
        .current_dir(super::root())
        .env_remove("L2D2_PLUGIN_PATH")
        .env("L2D2_CACHE_DIR", std::env::temp_dir().join("l2d2-test-cache"))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn the binary");
    let out = l2d2_tests::drain(child.stdout.take().expect("stdout"));
    let err = l2d2_tests::drain(child.stderr.take().expect("stderr"));
    let start = Instant::now();
    let (code, timed_out) = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break (status.code(), false);
        }
        if start.elapsed() > timeout {
            let _ = child.kill();
            let _ = child.wait();
            break (None, true);
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Outcome { code, stdout: out.join().unwrap_or_default(), stderr: err.join().unwrap_or_default(), timed_out }
}

/// What is wrong with one case's outcome, if anything.
fn judge(case: &Case, tmp: &Path, o: &Outcome) -> Option<String> {
    let first = o.stderr.lines().next().unwrap_or("").chars().take(200).collect::<String>();
    if o.timed_out {
        return Some(format!("ran past {} s", case.timeout_s));
    }
    if o.code == Some(101) || o.stderr.contains("panicked at") {
        return Some(format!("panicked: {first}"));
    }
    if o.code != Some(case.exit) {
        return Some(format!("exit {:?}, expected {}: {first}", o.code, case.exit));
    }
    let fragment = case.stderr.replace("{tmp}", &tmp.display().to_string()).to_lowercase();
    if !o.stderr.to_lowercase().contains(&fragment) {
        return Some(format!("stderr lacks \"{fragment}\": {first}"));
    }
    if let Some(max) = case.stderr_max_bytes
        && o.stderr.len() > max
    {
        return Some(format!("stderr is {} bytes, at most {max} expected", o.stderr.len()));
    }
    if let Some(x) = &case.stdout_excludes
        && o.stdout.contains(x.as_str())
    {
        return Some(format!("stdout contains \"{x}\""));
    }
    None
}

#[test]
fn every_bad_input_gets_its_exit_code_and_a_message_that_names_it() {
    let root = super::root();
    let dir = root.join("tests/data/bad-inputs");
    let text = std::fs::read_to_string(dir.join("cases.toml")).expect("read cases.toml");
    let corpus: Corpus = toml::from_str(&text).expect("cases.toml parses");
    let files = dir.join("files");
    let mut names = std::collections::HashSet::new();
    for c in &corpus.case {
        assert!(names.insert(c.name.as_str()), "case {} is listed twice", c.name);
    }
    // Two cases at a time: the machine has two cores and most cases exit within a second.
    let cases: Vec<&Case> = corpus.case.iter().collect();
    let failures = std::sync::Mutex::new(Vec::new());
    let next = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(case) = cases.get(i) else { break };
                    let tmp = super::temp_dir(&format!("bad-input-{i}"));
                    let args: Vec<String> = case
                        .args
                        .iter()
                        .map(|a| {
                            a.replace("{files}", &files.display().to_string())
                                .replace("{tmp}", &tmp.display().to_string())
                        })
                        .collect();
                    let outcome = run_with_timeout(&args, Duration::from_secs(case.timeout_s));
                    if let Some(why) = judge(case, &tmp, &outcome) {
                        failures.lock().unwrap().push(format!("{} [{}]: {why}", case.name, case.class));
                    }
                    let _ = std::fs::remove_dir_all(&tmp);
                }
            });
        }
    });
    let failures = failures.into_inner().unwrap();
    assert!(failures.is_empty(), "{} of {} cases failed:\n{}", failures.len(), cases.len(), failures.join("\n"));
    assert!(cases.len() >= 90, "the corpus shrank to {} cases", cases.len());
}

/// A full standard output (a disk out of space, `> /dev/full`) is a named failure, exit 1,
/// for a plain table, JSON and a listing alike; never a panic.
#[cfg(target_os = "linux")]
#[test]
fn a_full_standard_output_exits_1_with_a_message() {
    for args in [
        &["fk", "--q", "0.3,-1.2,1.1,-0.4,1.0,0.7"][..],
        &["fk", "--q", "0.3,-1.2,1.1,-0.4,1.0,0.7", "--json"],
        &["plugins", "list"],
    ] {
        let full = std::fs::OpenOptions::new().write(true).open("/dev/full").expect("/dev/full");
        let out = Command::new(env!("CARGO_BIN_EXE_l2d2-under-test"))
            .args(args)
            .env_remove("L2D2_PLUGIN_PATH")
            .stdin(Stdio::null())
            .stdout(full)
            .stderr(Stdio::piped())
            .output()
            .expect("run the binary");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains("cannot write to standard output: No space left on device"), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}
