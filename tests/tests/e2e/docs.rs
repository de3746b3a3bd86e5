//! The README and the guides in `docs/` as a reader uses them: every `l2d2` command of a `sh`
//! block parses (its subcommand and flags exist, its values are valid), and the `sh run`
//! blocks of each guide run, in order, in a scratch folder, with `l2d2` on the PATH.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::{root, temp_dir};

/// The Markdown a reader follows (the changelog keeps history, not instructions).
fn documents() -> Vec<PathBuf> {
    let mut files = vec![root().join("README.md")];
    let mut guides: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .expect("docs/")
        .map(|e| e.expect("docs entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    guides.sort();
    files.extend(guides);
    files
}

/// A fenced shell block: where it starts, whether it is run, its text.
struct Block {
    line: usize,
    run: bool,
    text: String,
}

fn shell_blocks(markdown: &str) -> Vec<Block> {
    let (mut blocks, mut open): (Vec<Block>, Option<Block>) = (Vec::new(), None);
    for (i, line) in markdown.lines().enumerate() {
        let fence = line.trim_start().strip_prefix("```");
        match (&mut open, fence) {
            (None, Some(info)) => {
                let mut words = info.split_whitespace();
                if words.next() == Some("sh") {
                    open = Some(Block { line: i + 1, run: words.any(|w| w == "run"), text: String::new() });
                } else {
                    // Another language (or none): skipped to its closing fence.
                    open = Some(Block { line: 0, run: false, text: String::new() });
                }
            }
            (Some(_), Some(_)) => {
                if let Some(b) = open.take().filter(|b| b.line > 0) {
                    blocks.push(b);
                }
            }
            (Some(b), None) => {
                b.text.push_str(line);
                b.text.push('\n');
            }
            (None, None) => {}
        }
    }
    blocks
}

/// Shell words of one command line, up to a comment, pipe, redirection or `&&` (quotes
/// removed, `\\` line continuations already joined).
fn words(line: &str) -> Vec<String> {
    let (mut out, mut word, mut quote, mut started) = (Vec::new(), String::new(), None::<char>, false);
    for c in line.chars() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), c) => word.push(c),
            (None, '"' | '\'') => {
                quote = Some(c);
                started = true;
            }
            (None, c) if c.is_whitespace() => {
                if started || !word.is_empty() {
                    out.push(std::mem::take(&mut word));
                    started = false;
                }
            }
            (None, '#' | '|' | '>' | '<' | ';' | '&') if word.is_empty() && !started => break,
            (None, c) => word.push(c),
        }
    }
    if started || !word.is_empty() {
        out.push(word);
    }
    out
}

/// The `l2d2` commands of a block (the words after `l2d2`, or after `cargo run ... --`),
/// each with its line in the block.
fn l2d2_commands(block: &str) -> Vec<(usize, Vec<String>)> {
    let joined = block.replace("\\\n", " ");
    let mut found = Vec::new();
    for (i, line) in joined.lines().enumerate() {
        let w = words(line.trim());
        let args = match w.first().map(String::as_str) {
            Some("l2d2") => w[1..].to_vec(),
            Some("cargo") if w.iter().any(|x| x == "l2d2") => match w.iter().position(|x| x == "--") {
                Some(k) => w[k + 1..].to_vec(),
                None => continue,
            },
            _ => continue,
        };
        found.push((i, args));
    }
    found
}

#[test]
fn every_l2d2_command_the_docs_show_parses() {
    let mut checked = 0;
    let mut failures = Vec::new();
    for file in documents() {
        let text = std::fs::read_to_string(&file).unwrap();
        for b in shell_blocks(&text) {
            for (i, args) in l2d2_commands(&b.text) {
                checked += 1;
                if let Err(e) = l2d2::cli::check_command_line(&args) {
                    let first = e.lines().next().unwrap_or_default().to_string();
                    failures.push(format!("{}:{}: l2d2 {}: {first}", file.display(), b.line + 1 + i, args.join(" ")));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{} of {checked} commands do not parse:\n{}", failures.len(), failures.join("\n"));
    assert!(checked >= 60, "only {checked} commands found: is the block syntax still ```sh?");
    // A misspelt flag is caught.
    assert!(l2d2::cli::check_command_line(&["expert".into(), "--tsak".into(), "lift".into()]).is_err());
}

#[test]
fn the_readme_is_read_in_five_minutes_and_links_its_guides() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let lines = readme.lines().count();
    assert!(lines <= 300, "README.md has {lines} lines; the guides in docs/ hold the rest");
    for guide in documents().iter().skip(1) {
        let name = guide.file_name().unwrap().to_string_lossy().into_owned();
        if name != "architecture.md" {
            assert!(readme.contains(&format!("docs/{name}")), "README.md does not link docs/{name}");
        }
    }
}

/// The guides whose `sh run` blocks a test below runs; a guide that gains some must be listed.
/// (The statistics guide's sharded run is parsed only: `learning.rs` runs and merges shards.)
const RUN: [&str; 6] = [
    "docs/commands.md",
    "docs/performance.md",
    "docs/reproducing.md",
    "docs/segmentation.md",
    "docs/teaching.md",
    "docs/writing-a-task.md",
];
const RUN_BASELINE: &str = "docs/writing-a-baseline.md";

#[test]
fn every_guide_with_run_blocks_has_a_test() {
    for file in documents() {
        let text = std::fs::read_to_string(&file).unwrap();
        let rel = file.strip_prefix(root()).unwrap().to_string_lossy().into_owned();
        if shell_blocks(&text).iter().any(|b| b.run) {
            assert!(
                RUN.contains(&rel.as_str()) || rel == RUN_BASELINE,
                "{rel} has `sh run` blocks but no test runs them"
            );
        }
    }
}

/// Runs the `sh run` blocks of `guide` (relative to the root) one after another in one
/// scratch folder, as a reader pasting them would.
fn run_guide(guide: &str) {
    let text = std::fs::read_to_string(root().join(guide)).unwrap();
    let script: String = shell_blocks(&text).into_iter().filter(|b| b.run).map(|b| b.text).collect();
    assert!(!script.is_empty(), "{guide} has no `sh run` block");
    let dir = temp_dir(&format!("docs-{}", guide.replace(['/', '.'], "-")));
    let bin = dir.join(".bin");
    std::fs::create_dir_all(&bin).unwrap();
    std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_l2d2-under-test"), bin.join("l2d2")).unwrap();
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
    let out = Command::new("bash")
        .args(["-euo", "pipefail", "-c", &script])
        .current_dir(&dir)
        .env("PATH", path)
        .env_remove("L2D2_PLUGIN_PATH")
        .env("L2D2_CACHE_DIR", std::env::temp_dir().join("l2d2-test-cache"))
        .output()
        .expect("bash");
    let tail = |b: &[u8]| {
        let s = String::from_utf8_lossy(b);
        s.lines().rev().take(30).collect::<Vec<_>>().into_iter().rev().collect::<Vec<_>>().join("\n")
    };
    assert!(
        out.status.success(),
        "{guide}: its `sh run` blocks failed ({}):\n--- stdout\n{}\n--- stderr\n{}",
        out.status,
        tail(&out.stdout),
        tail(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(Path::new(&dir));
}

#[test]
fn the_command_reference_runs() {
    run_guide(RUN[0]);
}

#[test]
fn the_performance_guide_runs() {
    run_guide(RUN[1]);
}

#[test]
fn the_reproduction_guide_runs() {
    run_guide(RUN[2]);
}

#[test]
fn the_segmentation_guide_runs() {
    run_guide(RUN[3]);
}

#[test]
fn the_teaching_guide_runs() {
    run_guide(RUN[4]);
}

#[test]
fn the_task_authors_guide_runs() {
    run_guide(RUN[5]);
}

#[test]
fn the_baseline_authors_guide_runs() {
    run_guide(RUN_BASELINE);
}

#[test]
fn the_doc_block_reader_splits_like_a_shell() {
    assert_eq!(
        words("l2d2 segment --prompts \"red cube,blue bowl\" -o x.png  # a comment"),
        ["l2d2", "segment", "--prompts", "red cube,blue bowl", "-o", "x.png"]
    );
    assert_eq!(words("l2d2 tasks --json | head"), ["l2d2", "tasks", "--json"]);
    let found =
        l2d2_commands("# a comment\nl2d2 expert \\\n  --task lift\ncargo run --release --bin l2d2 -- tasks\ncd x\n");
    assert_eq!(found.len(), 2);
    assert_eq!(found[0].1, ["expert", "--task", "lift"]);
    assert_eq!(found[1].1, ["tasks"]);
    let blocks = shell_blocks("text\n```sh run\nl2d2 tasks\n```\n```toml\nl2d2 = 1\n```\n```sh\nl2d2 fk\n```\n");
    assert_eq!(blocks.len(), 2);
    assert!(blocks[0].run && !blocks[1].run);
}
