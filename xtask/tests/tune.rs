//! End to end: a tiny tuning runs every candidate of its grid, halves, chooses, runs the choice
//! on held-out seeds of their own length, and resumes without recomputing anything.

mod common;

use common::binary;

#[test]
fn a_tiny_tuning_chooses_on_training_runs_and_judges_on_held_out_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let args = [
        "tune",
        "table1",
        "--runs",
        "1",
        "--rounds",
        "2",
        "--episodes",
        "2",
        "--held-out",
        "1",
        "--held-out-episodes",
        "3",
        "--alphas",
        "0.1,0.3",
        "--dampings",
        "1e-2",
        "--deltas",
        "1e-2",
        "--seed",
        "5",
        "--jobs",
        "2",
        "--out",
        out,
    ];
    let status = binary().args(args).status().expect("xtask runs");
    assert!(status.success(), "xtask {args:?} failed");

    let tune_dir = dir.path().join("tune");
    let record: serde_json::Value = serde_json::from_slice(
        &std::fs::read(tune_dir.join("table1/tune.json")).expect("tune.json is written"),
    )
    .unwrap();
    assert_eq!(record["grid"].as_array().unwrap().len(), 2);
    // The record names the physics its runs used: those a held-out run file records.
    let run_file = walk(&tune_dir.join("table1-held-out"))
        .into_iter()
        .find(|f| {
            let name = f.file_name().unwrap().to_string_lossy().into_owned();
            name.starts_with("run-") && name.ends_with(".json") && !name.contains("timing")
        })
        .expect("a held-out run file");
    let some_run: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&run_file).unwrap()).unwrap();
    assert_eq!(record["physics"], some_run["settings"]["task"]["snake"]);

    assert_eq!(record["held_out_episodes"], 3);
    // Two candidates, one run each, then the better one with two runs (one new): 3 runs of
    // 2 episodes per method.
    assert_eq!(record["budget_episodes"], 6);
    let methods = record["methods"].as_array().unwrap();
    assert_eq!(methods.len(), 3, "Table 1's three methods");
    for m in methods {
        let name = m["method"].as_str().unwrap();
        let rounds = m["rounds"].as_array().unwrap();
        assert_eq!(rounds.len(), 2);
        assert_eq!(rounds[0]["scores"].as_array().unwrap().len(), 2);
        let last = rounds[1]["scores"].as_array().unwrap();
        assert_eq!(last.len(), 1);
        assert_eq!(last[0]["runs"], 2);
        assert_eq!(
            m["choice"], last[0]["candidate"],
            "{name}: the last round's survivor"
        );
        assert_eq!(m["held_out"]["runs"], 1);
        // The training runs have the training length, the held-out runs their own.
        let choice = &m["choice"];
        let stem = format!(
            "{name}_alpha{}_delta{}_eps{}",
            choice["alpha"], choice["delta"], choice["damping"]
        );
        let episodes = |plan: &str, run: usize| {
            let file = tune_dir.join(format!("{plan}/{stem}/run-{run:03}.json"));
            let run: serde_json::Value =
                serde_json::from_slice(&std::fs::read(&file).unwrap_or_else(|e| {
                    panic!("{}: {e}", file.display());
                }))
                .unwrap();
            run["episodes"].as_array().unwrap().len()
        };
        assert_eq!(episodes("table1-training", 1), 2);
        assert_eq!(episodes("table1-held-out", 0), 3);
    }
    let md = std::fs::read_to_string(tune_dir.join("table1/tune.md")).unwrap();
    assert!(md.contains("Chosen: alpha = "), "{md}");

    // A second call finds every run and recomputes none.
    let training = tune_dir.join("table1-training");
    let stamp = |p: &std::path::Path| std::fs::metadata(p).unwrap().modified().unwrap();
    let files: Vec<_> = walk(&training);
    let before: Vec<_> = files.iter().map(|f| stamp(f)).collect();
    let status = binary().args(args).status().expect("xtask runs");
    assert!(status.success());
    let after: Vec<_> = files.iter().map(|f| stamp(f)).collect();
    assert_eq!(before, after, "a training run was recomputed");
}

fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            out.extend(walk(&path));
        } else if path.extension().is_some_and(|e| e == "json") {
            out.push(path);
        }
    }
    out.sort();
    out
}
