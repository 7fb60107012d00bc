//! The binary inside a Slurm array task, simulated by the child's environment alone (the test
//! process's own environment is left as it is): the share and the threads come from the
//! task's variables and the first line says so, `--shard` overrides them, and an inconsistent
//! set stops the command before any run. scripts/test-slurm.sh runs the same on a real Slurm.

mod common;

use std::path::Path;
use std::process::Output;

/// A tiny reproduction (Table 1, 2 runs of 3 episodes) into `out` with exactly the Slurm
/// variables `vars` (any others of the test's environment removed).
fn in_task(out: &Path, vars: &[(&str, &str)], extra: &[&str]) -> Output {
    let mut c = common::binary();
    c.envs(vars.iter().copied());
    c.args(common::tiny_args(out, extra));
    c.output().expect("xtask runs")
}

fn first_line(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .next()
        .unwrap_or("")
        .to_string()
}

fn runs_present(out: &Path) -> Vec<bool> {
    (0..2)
        .map(|run| {
            out.join(format!("table1/off-nac/run-{run:03}.json"))
                .is_file()
        })
        .collect()
}

/// Task 1 of `--array=0-1`.
const SECOND_OF_TWO: [(&str, &str); 5] = [
    ("SLURM_ARRAY_TASK_ID", "1"),
    ("SLURM_ARRAY_TASK_MIN", "0"),
    ("SLURM_ARRAY_TASK_MAX", "1"),
    ("SLURM_ARRAY_TASK_STEP", "1"),
    ("SLURM_ARRAY_TASK_COUNT", "2"),
];

#[test]
fn an_array_task_runs_its_share_and_says_so_first() {
    let dir = tempfile::tempdir().unwrap();
    let mut vars = SECOND_OF_TWO.to_vec();
    vars.push(("SLURM_CPUS_PER_TASK", "1"));
    let o = in_task(dir.path(), &vars, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        first_line(&o),
        "shard 2/2 from Slurm array task 1 of 0-1; 1 jobs from SLURM_CPUS_PER_TASK"
    );
    // Share 2 of 2 is run 1 alone.
    assert_eq!(runs_present(dir.path()), [false, true]);
}

#[test]
fn an_explicit_shard_wins_over_the_array() {
    let dir = tempfile::tempdir().unwrap();
    let o = in_task(
        dir.path(),
        &SECOND_OF_TWO,
        &["--shard", "1/2", "--jobs", "1"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        first_line(&o).starts_with("off-nac reproduction") && first_line(&o).ends_with("shard 1/2"),
        "{}",
        first_line(&o)
    );
    assert_eq!(runs_present(dir.path()), [true, false]);
}

#[test]
fn an_inconsistent_array_stops_before_any_run() {
    let dir = tempfile::tempdir().unwrap();
    // --array=0,1,3 as Slurm describes it: three tasks between 0 and 3.
    let irregular = [
        ("SLURM_ARRAY_TASK_ID", "1"),
        ("SLURM_ARRAY_TASK_MIN", "0"),
        ("SLURM_ARRAY_TASK_MAX", "3"),
        ("SLURM_ARRAY_TASK_STEP", "1"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
    ];
    let partial = &SECOND_OF_TWO[..3];
    for vars in [&irregular[..], partial] {
        let o = in_task(dir.path(), vars, &["--jobs", "1"]);
        assert!(!o.status.success());
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(
            stderr.contains("inconsistent Slurm array variables"),
            "{stderr}"
        );
        assert!(
            o.stdout.is_empty(),
            "{}",
            String::from_utf8_lossy(&o.stdout)
        );
        assert!(!dir.path().join("table1").exists(), "a run was started");
    }
}
