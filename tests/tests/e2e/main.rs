//! End-to-end tests: the `l2d2` binary as a user runs it.

mod bad_inputs;
mod baselines;
mod camera;
mod docs;
mod kinematics;
mod learned_segmenter;
mod learning;
mod limits;
mod onnx_segmenter;
mod perception;
mod plugins;
mod sdk;
mod tasks;
mod teaching;

pub use l2d2_tests::{Cost, Run, install_fixture, root, run_bin, scene, temp_dir};

/// Runs the binary under test.
/// `reproduce` flags for the tests that check reports, seeds, shards or statistics rather than
/// success rates: one policy member and no augmented copies train about 3.4x faster.
pub const LEAN_POLICY: [&str; 6] = ["--ensemble", "1", "--perturbed-copies", "0", "--grasp-copies", "0"];

pub fn l2d2(args: &[&str]) -> Run {
    run_bin(env!("CARGO_BIN_EXE_l2d2-under-test"), args)
}

/// Runs the binary under test and measures its peak memory and time.
pub fn l2d2_measured(args: &[&str]) -> (Run, Cost) {
    l2d2_tests::run_bin_measured(env!("CARGO_BIN_EXE_l2d2-under-test"), args)
}
