//! `l2d2 report merge`: the partial reports of `reproduce --shard I/N` (one per array task of
//! a scheduler) combined into the report one unsharded run writes.

use std::path::PathBuf;

use clap::{Args, Subcommand};

use super::{CliError, CliResult, print_json};
use l2d2_eval::experiment::{PartialReport, merge};

#[derive(Debug, Subcommand)]
pub enum ReportCommand {
    /// Merge the partial reports of every shard of one run into report.json, report.md and
    /// the charts, exactly as the unsharded run writes them.
    #[command(after_help = "Example (a run split in 4, e.g. a Slurm array 0-3):\n  \
l2d2 reproduce --master-seeds 5 --shard $SLURM_ARRAY_TASK_ID/4 --out parts/$SLURM_ARRAY_TASK_ID\n  \
l2d2 report merge --out out/merged parts/0 parts/1 parts/2 parts/3")]
    Merge(MergeArgs),
}

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Folder for the merged report.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Output folders of the shards (each holding partial.json), or partial.json files.
    #[arg(required = true, value_name = "PARTIAL_DIR")]
    partials: Vec<PathBuf>,
    /// Print report.json to stdout too.
    #[arg(long)]
    json: bool,
}

pub fn run(c: ReportCommand) -> CliResult {
    match c {
        ReportCommand::Merge(a) => merge_cmd(a),
    }
}

fn merge_cmd(a: MergeArgs) -> CliResult {
    let mut partials = Vec::with_capacity(a.partials.len());
    for p in &a.partials {
        let file = if p.is_dir() { p.join("partial.json") } else { p.clone() };
        let text = l2d2_core::files::read_capped(&file, l2d2_core::files::MAX_REPORT_BYTES)
            .map_err(|e| CliError::domain(format!("{}: {e}", file.display())))?;
        let report: PartialReport = serde_json::from_str(&text)
            .map_err(|e| CliError::domain(format!("{}: not a partial report: {e}", file.display())))?;
        partials.push((file.display().to_string(), report));
    }
    let outcome = merge(partials).map_err(|e| CliError::domain(e.to_string()))?;
    let set = l2d2_core::files::OutputFolder::begin(&a.out).map_err(|e| CliError::domain(format!("--out: {e}")))?;
    let report = l2d2_eval::report::write(&outcome, set.path()).map_err(CliError::domain)?;
    set.commit().map_err(|e| CliError::domain(format!("writing {}: {e}", a.out.display())))?;
    if a.json {
        return print_json(&report);
    }
    println!(
        "merged {} shard(s): {} result rows; report: {}",
        a.partials.len(),
        report.results.len(),
        a.out.join("report.md").display()
    );
    Ok(())
}
