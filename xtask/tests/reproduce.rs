//! End to end: a tiny reproduction writes its files, resumes without recomputing or losing
//! anything, and gives the same results with one job or two.

mod common;

use std::path::Path;

use common::binary;

fn xtask(args: &[&str]) {
    let status = binary().args(args).status().expect("xtask runs");
    assert!(status.success(), "xtask {args:?} failed");
}

fn tiny(out: &Path, jobs: &str, extra: &[&str]) {
    let mut args = common::tiny_args(out, &["--jobs", jobs]);
    args.extend_from_slice(extra);
    xtask(&args);
}

#[test]
fn tiny_reproduction_writes_resumes_and_ignores_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let one = dir.path().join("one");
    let two = dir.path().join("two");

    // An interrupted reproduction: only the first shard (run 0) finishes.
    tiny(&one, "1", &["--shard", "1/2"]);
    let run0 = one.join("table1/off-nac/run-000.json");
    let run1 = one.join("table1/off-nac/run-001.json");
    assert!(run0.is_file());
    assert!(!run1.exists());
    let run0_bytes = std::fs::read(&run0).unwrap();
    let run0_modified = std::fs::metadata(&run0).unwrap().modified().unwrap();

    // The second call finishes the rest and leaves run 0 alone.
    tiny(&one, "1", &[]);
    assert_eq!(
        std::fs::read(&run0).unwrap(),
        run0_bytes,
        "run 0 was recomputed"
    );
    assert_eq!(
        std::fs::metadata(&run0).unwrap().modified().unwrap(),
        run0_modified
    );
    for method in ["off-nac", "on-nac"] {
        for run in 0..2 {
            let stem = one.join(format!("table1/{method}/run-{run:03}"));
            assert!(stem.with_extension("json").is_file(), "{method} run {run}");
            let csv = std::fs::read_to_string(stem.with_extension("csv")).unwrap();
            assert_eq!(csv.lines().count(), 1 + 3, "header and three episodes");
        }
    }
    for f in [
        "summary.json",
        "summary.md",
        "figure5-off-nac.svg",
        "figure5-off-nac.png",
        "figure5-on-nac.png",
    ] {
        assert!(one.join("table1").join(f).is_file(), "{f}");
    }
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(one.join("table1/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["methods"][0]["runs"], 2);
    assert_eq!(summary["master_seed"], 11);
    // No temporary files are left behind.
    for entry in std::fs::read_dir(one.join("table1/off-nac")).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        assert!(!name.contains(".tmp"), "{name}");
    }

    // Two jobs give the same results as one.
    tiny(&two, "2", &[]);
    for method in ["off-nac", "on-nac"] {
        for run in 0..2 {
            let a = one.join(format!("table1/{method}/run-{run:03}.json"));
            let b = two.join(format!("table1/{method}/run-{run:03}.json"));
            // Run files hold results only: byte-identical whatever the number of jobs.
            assert_eq!(
                std::fs::read(&a).unwrap(),
                std::fs::read(&b).unwrap(),
                "{method} run {run}"
            );
        }
    }

    // `report` merges what is there: it writes the summary anew.
    std::fs::remove_file(one.join("table1/summary.md")).unwrap();
    xtask(&["report", one.to_str().unwrap()]);
    assert!(one.join("table1/summary.md").is_file());
    // `report` takes the master seed from the run files.
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(one.join("table1/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["master_seed"], 11);
    assert_eq!(summary["partial"], false);
}
