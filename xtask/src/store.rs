//! Finished runs on disk: one JSON file and one CSV file per run, written to a temporary name
//! and renamed, so that a run is either wholly there or not at all, and a timing file beside
//! them. A run file holds everything that determines it (experiment, method, run index, seeds,
//! every setting, the code revision) and results only, so that a rerun writes the same bytes;
//! `resume` decides which files a reproduction may reuse. `--shard I/N` takes every N-th run.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use bench_tasks::experiments::{PolicyForm, max_abs_leaf_coefficient};
use hier_policy::HierarchicalCpgPolicy;
use serde::{Deserialize, Serialize};

pub use bench_tasks::experiments::record::{RunId, RunRecord, RunSettings};

/// The per-episode quantities of the learning curves, pure functions of the episode records:
/// at home in the library's scoring, named here too for the callers that reach them through
/// the store.
pub use bench_tasks::experiments::scoring::{average_reward, episodes_since_contact};

/// How long a run took: written beside the run file (`run-NNN.timing.json`), never inside it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Wall-clock seconds of the run.
    pub seconds: f64,
    /// Worker threads of the reproduction that computed it.
    pub jobs: usize,
}

/// The effective leaf coefficients Theta of eq. 32 (hierarchical policy; empty otherwise).
pub fn leaf_theta(policy: PolicyForm, theta: &[f64]) -> Vec<f64> {
    match policy {
        PolicyForm::Hierarchical => {
            let tree = HierarchicalCpgPolicy::new().tree();
            let mut leaves = vec![0.0; tree.leaf_count()];
            tree.effective_coefficients(theta, &mut leaves);
            leaves
        }
        PolicyForm::Flat4 | PolicyForm::Flat32 => Vec::new(),
    }
}

/// The directory of one method of one experiment.
pub fn method_dir(out: &Path, experiment: &str, method: &str) -> PathBuf {
    out.join(experiment).join(method)
}

/// The JSON file of one run.
pub fn run_path(out: &Path, experiment: &str, method: &str, run: usize) -> PathBuf {
    method_dir(out, experiment, method).join(format!("run-{run:03}.json"))
}

/// The timing file of one run.
pub fn timing_path(out: &Path, experiment: &str, method: &str, run: usize) -> PathBuf {
    method_dir(out, experiment, method).join(format!("run-{run:03}.timing.json"))
}

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .context("a file path has a parent directory")?;
    fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let tmp = dir.join(format!(
        ".{}{TMP_MARK}{}-{}",
        path.file_name().and_then(|n| n.to_str()).unwrap_or("file"),
        host_name(),
        std::process::id()
    ));
    {
        let mut f =
            fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    fs::rename(&tmp, path).with_context(|| format!("renaming into {}", path.display()))?;
    Ok(())
}

/// What marks a temporary file: `.<name>.tmp-<host>-<pid>`.
pub const TMP_MARK: &str = ".tmp-";

/// This machine's name, for temporary files that shards on several machines write into one
/// shared folder.
pub fn host_name() -> String {
    fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .ok()
        .filter(|h| !h.is_empty() && !h.contains(['/', '-']))
        .unwrap_or_else(|| "host".to_string())
}

/// Writes a finished run: its CSV first, then its JSON (the JSON marks the run finished),
/// then its timing.
pub fn save_run(out: &Path, record: &RunRecord, timing: &Timing) -> Result<()> {
    let json_path = record_path(out, &record.id);
    write_atomic(&json_path.with_extension("csv"), &episodes_csv(record)?)?;
    write_atomic(&json_path, &record.to_json()?)?;
    write_atomic(
        &timing_path(
            out,
            &record.id.study_dir(),
            &record.id.method_dir(),
            record.id.run,
        ),
        &serde_json::to_vec_pretty(timing)?,
    )?;
    Ok(())
}

/// The JSON file of the run `id`.
pub fn record_path(out: &Path, id: &RunId) -> PathBuf {
    run_path(out, &id.study_dir(), &id.method_dir(), id.run)
}

/// What [`ensure_csv`] found beside a run file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CsvState {
    /// The CSV is the one the JSON gives.
    Matches,
    /// There was none; it was written.
    Written,
    /// It differed from the one the JSON gives (damaged or edited); it was rewritten.
    Rewritten,
}

/// Checks the CSV beside the run file at `json_path` against the one `record` gives, and
/// writes it where it is missing or differs: the CSV is derived from the JSON, never read.
pub fn ensure_csv(json_path: &Path, record: &RunRecord) -> Result<CsvState> {
    let path = json_path.with_extension("csv");
    let wanted = episodes_csv(record)?;
    let state = match fs::read(&path) {
        Ok(found) if found == wanted => return Ok(CsvState::Matches),
        Ok(_) => CsvState::Rewritten,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => CsvState::Written,
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    write_atomic(&path, &wanted)?;
    Ok(state)
}

/// The seconds a run took, from its timing file (0 when there is none).
pub fn run_seconds(out: &Path, record: &RunRecord) -> f64 {
    fs::read(timing_path(
        out,
        &record.id.study_dir(),
        &record.id.method_dir(),
        record.id.run,
    ))
    .ok()
    .and_then(|b| serde_json::from_slice::<Timing>(&b).ok())
    .map_or(0.0, |t| t.seconds)
}

/// The learning curve as CSV, one row per episode, theta (and for the tree the leaf
/// coefficients) spread over columns.
pub fn episodes_csv(record: &RunRecord) -> Result<Vec<u8>> {
    let policy = record.id.settings.method.policy;
    let episodes = &record.outcome.episodes;
    let mut w = csv::Writer::from_writer(Vec::new());
    let dim = episodes.first().map_or(0, |e| e.theta.len());
    let leaves = episodes
        .first()
        .map_or(0, |e| leaf_theta(policy, &e.theta).len());
    let tree = HierarchicalCpgPolicy::new().tree();
    let mut header: Vec<String> = [
        "episode",
        "steps",
        "started_fresh",
        "total_reward",
        "average_reward",
        "collisions",
        "successes",
        "episodes_since_contact",
        "sigma",
        "layer",
        "eta_norm",
        "effective_trajectories",
        "held_iterations",
        "step_length",
        "fisher_quadratic",
        "effective_steps",
        "saturated_share",
        "max_abs_leaf_theta",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    header.extend((0..dim).map(|i| format!("theta_{i}")));
    header.extend((0..leaves).map(|i| format!("leaf_theta_{}", i + 1)));
    w.write_record(&header)?;
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    for (e, since) in episodes.iter().zip(episodes_since_contact(episodes)) {
        let layer = match policy {
            PolicyForm::Hierarchical => e.iterations.last().and_then(|i| tree.layer_of(i.block())),
            PolicyForm::Flat4 | PolicyForm::Flat32 => None,
        };
        let mut row = vec![
            e.episode.to_string(),
            e.steps.to_string(),
            e.started_fresh.to_string(),
            e.total_reward.to_string(),
            average_reward(e).to_string(),
            e.collisions.to_string(),
            e.successes.to_string(),
            since.to_string(),
            e.sigma.to_string(),
            layer.map_or(String::new(), |l| l.to_string()),
            opt(e.eta_norm()),
            opt(e.effective_sample_size()),
            e.held_iterations().to_string(),
            opt(e.iterations.last().and_then(|i| i.step_length())),
            opt(e.last_gradient().map(|g| g.fisher_quadratic)),
            opt(e.last_gradient().map(|g| g.effective_steps)),
            opt(e.last_gradient().map(|g| g.saturated_share)),
            opt(max_abs_leaf_coefficient(policy, &e.theta)),
        ];
        row.extend(e.theta.iter().map(|x| x.to_string()));
        row.extend(leaf_theta(policy, &e.theta).iter().map(|x| x.to_string()));
        w.write_record(&row)?;
    }
    Ok(w.into_inner()?)
}

/// The run index of a run file's name `run-NNN.json` (any number of digits); `None` for every
/// other name (CSV and timing files, backups such as `run-000-backup.json`, temporary files).
pub fn run_index_of(name: &str) -> Option<usize> {
    let digits = name.strip_prefix("run-")?.strip_suffix(".json")?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// The run files of one method directory by their names, in run order: `(run index, path)`.
/// Two files naming the same run (`run-000.json` and `run-0000.json`) are an error.
pub fn run_files(out: &Path, experiment: &str, method: &str) -> Result<Vec<(usize, PathBuf)>> {
    let dir = method_dir(out, experiment, method);
    let mut files = Vec::new();
    if !dir.is_dir() {
        return Ok(files);
    }
    for entry in fs::read_dir(&dir).with_context(|| format!("listing {}", dir.display()))? {
        let path = entry?.path();
        if let Some(run) = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(run_index_of)
        {
            files.push((run, path));
        }
    }
    files.sort();
    for pair in files.windows(2) {
        if pair[0].0 == pair[1].0 {
            bail!(
                "{} and {} are both run {}: remove one",
                pair[0].1.display(),
                pair[1].1.display(),
                pair[0].0
            );
        }
    }
    Ok(files)
}

/// Reads one run file and checks it: its format and digest (an edit is named as such), and
/// that it is the run its place says it is.
pub fn read_run(path: &Path, study: &str, method: &str, run: usize) -> Result<RunRecord> {
    let bytes = fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let record = RunRecord::from_json(&bytes).with_context(|| format!("{}", path.display()))?;
    let id = &record.id;
    if (id.study_dir().as_str(), id.method_dir().as_str(), id.run) != (study, method, run) {
        bail!(
            "{} holds run {} of {}/{}, not run {run} of {study}/{method}: a copied or misplaced file",
            path.display(),
            id.run,
            id.study_dir(),
            id.method_dir()
        );
    }
    Ok(record)
}

/// Every finished run of one method, in run order. Files that are not named `run-NNN.json`
/// are not runs; an unreadable file, a duplicate or a file in the wrong place is an error.
pub fn load_runs(out: &Path, experiment: &str, method: &str) -> Result<Vec<RunRecord>> {
    run_files(out, experiment, method)?
        .into_iter()
        .map(|(run, path)| read_run(&path, experiment, method, run))
        .collect()
}

/// Writes `rows` as the per-run table `path` and returns the rows read back from it: what a
/// reader of the file has is what the numbers are computed from.
pub fn write_and_read_table(
    path: &Path,
    rows: &[bench_tasks::experiments::table::RunRow],
) -> Result<Vec<bench_tasks::experiments::table::RunRow>> {
    use bench_tasks::experiments::table;
    write_and_read(
        path,
        rows,
        |r| Ok(table::write_csv(r)?),
        |b| Ok(table::read_csv(b)?),
    )
}

/// Writes `rows` to `path` as `write` encodes them, reads the file back with `read` and
/// returns what it read, which must be `rows`: the tables the commands publish are computed
/// from the rows their files hold.
pub fn write_and_read<T: PartialEq>(
    path: &Path,
    rows: &[T],
    write: impl Fn(&[T]) -> Result<Vec<u8>>,
    read: impl Fn(&[u8]) -> Result<Vec<T>>,
) -> Result<Vec<T>> {
    write_atomic(path, &write(rows)?)?;
    let back = read(&fs::read(path).with_context(|| format!("reading {}", path.display()))?)
        .with_context(|| format!("{}", path.display()))?;
    if back != rows {
        bail!(
            "{}: the table does not read back to its rows",
            path.display()
        );
    }
    Ok(back)
}

/// Writes `DIR/STUDY/runs.csv` for every study directory under `dir` that holds method
/// directories with run files (every run file read and checked), and prints what it wrote.
pub fn write_tables(dir: &Path) -> Result<()> {
    if !dir.is_dir() {
        bail!("{} is not a directory of results", dir.display());
    }
    let mut studies: Vec<PathBuf> = fs::read_dir(dir)
        .with_context(|| format!("listing {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    studies.sort();
    let mut written = 0;
    for study in studies {
        let name = study
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or_default()
            .to_string();
        let mut methods: Vec<String> = fs::read_dir(&study)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_dir())
            .filter_map(|p| p.file_name().and_then(|n| n.to_str()).map(str::to_string))
            .collect();
        methods.sort();
        let mut rows = Vec::new();
        for method in &methods {
            rows.extend(
                load_runs(dir, &name, method)?
                    .iter()
                    .map(bench_tasks::experiments::table::RunRow::of),
            );
        }
        if rows.is_empty() {
            continue;
        }
        let path = study.join(bench_tasks::experiments::table::RUNS_CSV);
        write_and_read_table(&path, &rows)?;
        println!("{}: {} runs", path.display(), rows.len());
        written += 1;
    }
    if written == 0 {
        bail!("no run files under {}", dir.display());
    }
    Ok(())
}

/// A sealed record of run `run` of `method` under the paper's settings, for tests.
#[cfg(test)]
pub fn test_record(
    method: bench_tasks::experiments::Method,
    run: usize,
    outcome: bench_tasks::experiments::RunOutcome,
) -> RunRecord {
    let id = RunId {
        experiment: method.experiment(),
        method,
        variant: None,
        study: None,
        run,
        master_seed: 1,
        seed: run as u64,
        settings: RunSettings {
            method: bench_tasks::experiments::MethodSettings::paper(method),
            quick: false,
            episodes: outcome.episodes.len(),
        },
        revision: "test".into(),
    };
    RunRecord::seal(id, outcome).expect("a consistent test record")
}

/// A share of the runs: `--shard I/N` takes the runs i with i mod N = I - 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// I, from 1.
    pub index: usize,
    /// N.
    pub count: usize,
}

impl Shard {
    /// Every run.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// Whether run `run` belongs to this shard.
    pub fn contains(&self, run: usize) -> bool {
        run % self.count == self.index - 1
    }
}

impl std::str::FromStr for Shard {
    type Err = anyhow::Error;

    fn from_str(s: &str) -> Result<Self> {
        let (i, n) = s
            .split_once('/')
            .context("a shard is written I/N, for example 2/4")?;
        let index: usize = i.trim().parse().context("shard index I")?;
        let count: usize = n.trim().parse().context("shard count N")?;
        if count == 0 || index == 0 || index > count {
            bail!("shard {index}/{count}: need 1 <= I <= N");
        }
        Ok(Shard { index, count })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bench_tasks::experiments::{Experiment, Method, RunOutcome};
    use bench_tasks::learning::Evaluation;
    use nac::{CriticFailure, EpisodeRecord, Iteration, LstdError, NaturalGradient};

    #[test]
    fn catalogue_names_are_their_serialised_names() {
        for method in Method::ALL {
            assert_eq!(serde_json::to_value(method).unwrap(), method.name());
        }
        for experiment in Experiment::ALL {
            assert_eq!(serde_json::to_value(experiment).unwrap(), experiment.name());
        }
    }

    #[test]
    fn a_run_record_round_trips_with_its_held_iterations() {
        let gradient = NaturalGradient {
            block: 0..2,
            eta: vec![0.5, -0.25],
            value_weights: vec![1.0],
            condition: 12.5,
            eta_norm: 0.5590169943749475,
            fisher_quadratic: 0.1,
            samples: 10.0,
            saturated_share: 0.2,
            effective_trajectories: 3.0,
            effective_steps: 40.0,
            recompute_time: std::time::Duration::from_millis(3),
            critic_time: std::time::Duration::from_millis(4),
        };
        let held = Iteration::Held {
            block: 0..2,
            failure: CriticFailure::from(LstdError::Singular {
                condition: f64::MAX,
            }),
        };
        let episode = EpisodeRecord {
            episode: 0,
            steps: 10,
            started_fresh: true,
            terminal: true,
            total_reward: -1.0,
            collisions: 1,
            successes: 0,
            sigma: 0.0,
            behaviour_theta: vec![1.0, 2.0],
            theta: vec![1.5, 1.75],
            iterations: vec![
                Iteration::Stepped {
                    gradient,
                    step_factor: 1.0,
                },
                held,
            ],
            stored_trajectories: 1,
            collect_time: std::time::Duration::from_millis(5),
        };
        let id = RunId {
            experiment: Experiment::Table1,
            method: Method::OffNac,
            variant: None,
            study: None,
            run: 0,
            master_seed: 2026,
            seed: 7,
            settings: RunSettings {
                method: bench_tasks::experiments::MethodSettings::paper(Method::OffNac),
                quick: true,
                episodes: 1,
            },
            revision: "abc".into(),
        };
        let record = RunRecord::seal(
            id,
            RunOutcome {
                theta0: vec![1.0, 2.0],
                episodes: vec![episode],
                first_pass: None,
                evaluation: Evaluation {
                    passes: 0,
                    contact: true,
                    steps: 12,
                },
                success: false,
            },
        )
        .unwrap();
        let back = RunRecord::from_json(&record.to_json().unwrap()).unwrap();
        let e = &back.outcome.episodes[0];
        assert_eq!(e.held_iterations(), 1);
        // The message survives; the typed error and the timings are not written.
        let failure = e.iterations[1].failure().unwrap();
        assert!(failure.message.contains("singular"), "{}", failure.message);
        assert_eq!(failure.error, None);
        assert_eq!(e.collect_time, std::time::Duration::ZERO);
        // The last iteration held theta, so the episode reports no eta.
        assert_eq!(e.eta(), None);
        assert_eq!(e.iterations[0].gradient().unwrap().eta, [0.5, -0.25]);
        // Everything else is as written.
        let mut expected = record.clone();
        let x = &mut expected.outcome.episodes[0];
        x.collect_time = std::time::Duration::ZERO;
        if let Iteration::Stepped { gradient, .. } = &mut x.iterations[0] {
            gradient.recompute_time = std::time::Duration::ZERO;
            gradient.critic_time = std::time::Duration::ZERO;
        }
        if let Iteration::Held { failure, .. } = &mut x.iterations[1] {
            failure.error = None;
        }
        assert_eq!(back, expected);
    }

    #[test]
    fn shards_partition_the_runs() {
        let shards: Vec<Shard> = (1..=3).map(|i| format!("{i}/3").parse().unwrap()).collect();
        for run in 0..20 {
            assert_eq!(shards.iter().filter(|s| s.contains(run)).count(), 1);
        }
        assert!("0/3".parse::<Shard>().is_err());
        assert!("4/3".parse::<Shard>().is_err());
        assert!("x".parse::<Shard>().is_err());
    }
}
