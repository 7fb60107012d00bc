//! End to end: the two studies run, write their per-run tables and summaries, resume without
//! recomputing anything, and refuse the sealed seed without `--sealed`.

mod common;

use common::binary;

fn study(which: &str, out: &str, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "study",
        which,
        "--quick",
        "--runs",
        "1",
        "--episodes",
        "11",
        "--seed",
        "5",
        "--jobs",
        "2",
        "--out",
        out,
    ];
    args.extend_from_slice(extra);
    binary().args(&args).output().expect("xtask runs")
}

#[test]
fn the_mechanism_study_writes_its_tables_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let first = study("mechanism", out, &[]);
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let text = String::from_utf8_lossy(&first.stdout);
    assert!(text.contains("2 diagnosed runs to compute"), "{text}");
    for file in [
        "mechanism-flat/runs.csv",
        "mechanism-diagnosed/runs.csv",
        "mechanism-diagnosed/episodes.csv",
        "mechanism/summary.md",
    ] {
        assert!(dir.path().join(file).is_file(), "{file} is missing");
    }
    // Seven alphas and two diagnosed methods, one run each; 11 episodes per diagnosed run.
    let lines = |f: &str| {
        std::fs::read_to_string(dir.path().join(f))
            .unwrap()
            .lines()
            .count()
    };
    assert_eq!(lines("mechanism-flat/runs.csv"), 1 + 7);
    assert_eq!(lines("mechanism-diagnosed/episodes.csv"), 1 + 2 * 11);
    let summary = std::fs::read_to_string(dir.path().join("mechanism/summary.md")).unwrap();
    assert!(
        summary.contains("The split-half agreement of eta"),
        "{summary}"
    );
    // Again: nothing to compute, the same tables.
    let before = std::fs::read(dir.path().join("mechanism-diagnosed/episodes.csv")).unwrap();
    let again = study("mechanism", out, &[]);
    assert!(again.status.success());
    assert!(
        String::from_utf8_lossy(&again.stdout).contains("0 diagnosed runs to compute"),
        "{}",
        String::from_utf8_lossy(&again.stdout)
    );
    assert_eq!(
        std::fs::read(dir.path().join("mechanism-diagnosed/episodes.csv")).unwrap(),
        before
    );
    // With tree runs of Table 4 beside it (here the diagnosed ones), the summary compares
    // them with each alpha.
    std::fs::create_dir_all(dir.path().join("table4")).unwrap();
    std::fs::copy(
        dir.path().join("mechanism-diagnosed/runs.csv"),
        dir.path().join("table4/runs.csv"),
    )
    .unwrap();
    assert!(study("mechanism", out, &[]).status.success());
    let summary = std::fs::read_to_string(dir.path().join("mechanism/summary.md")).unwrap();
    assert!(summary.contains("| 1000000 | "), "{summary}");
    assert!(summary.contains("P(a run of the tree better"), "{summary}");
    // A diagnostics file of another run is refused, not silently used.
    let a = dir
        .path()
        .join("mechanism-diagnosed/flat32/run-000.diagnostics.json");
    let b = dir
        .path()
        .join("mechanism-diagnosed/hierarchical/run-000.diagnostics.json");
    std::fs::copy(&b, &a).unwrap();
    let bad = study("mechanism", out, &[]);
    assert!(!bad.status.success());
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("do not belong to"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
}

#[test]
fn the_reuse_study_writes_its_verdicts_from_its_tables() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let run = study("reuse", out, &[]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let lines = |f: &str| {
        std::fs::read_to_string(dir.path().join(f))
            .unwrap()
            .lines()
            .count()
    };
    // Table 1: six K, two more M, on-NAC; Table 4: six K, two more M.
    assert_eq!(lines("reuse-table1/runs.csv"), 1 + 9);
    assert_eq!(lines("reuse-table4/runs.csv"), 1 + 8);
    let verdicts: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("reuse/verdicts.json")).unwrap())
            .unwrap();
    assert_eq!(verdicts["tasks"].as_array().unwrap().len(), 2);
    assert_eq!(verdicts["tasks"][0]["k10_against_k1"]["family"], 2);
    // The sealed seed is refused without --sealed.
    let sealed = binary()
        .args(["study", "reuse", "--quick", "--seed", "2028", "--out", out])
        .output()
        .unwrap();
    assert!(!sealed.status.success());
    assert!(String::from_utf8_lossy(&sealed.stderr).contains("give --sealed"));
}
