//! What the end-to-end tests of the binary share: the binary outside any Slurm array task, and
//! the arguments of the tiny reproduction they run (Table 1, 2 runs of 3 episodes, seed 11).

#![allow(dead_code)]

use std::path::Path;
use std::process::Command;

/// The variables that make the binary a Slurm array task's share.
pub const ARRAY_VARIABLES: [&str; 5] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_STEP",
    "SLURM_ARRAY_TASK_COUNT",
];

/// The binary, outside any Slurm array task the tests themselves may run in (whose variables
/// would give it a share of the runs and a number of threads).
pub fn binary() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_xtask"));
    for name in ARRAY_VARIABLES.iter().chain(&["SLURM_CPUS_PER_TASK"]) {
        c.env_remove(name);
    }
    c
}

/// `reproduce table1 --runs 2 --episodes 3 --seed 11 --out OUT`, then `extra`.
pub fn tiny_args<'a>(out: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec![
        "reproduce",
        "table1",
        "--runs",
        "2",
        "--episodes",
        "3",
        "--seed",
        "11",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    args
}
