//! Finished runs on disk: one JSON file and one CSV file per run, written to a temporary name
//! and renamed, so that a run is either wholly there or not at all. A second call skips the
//! runs that are there; `--shard I/N` takes every N-th run.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

/// One episode of one learning run, as plotted and written to the run's CSV.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRow {
    /// Episode index l, from 0.
    pub episode: usize,
    /// Steps taken.
    pub steps: usize,
    /// Whether the episode began at a start state.
    pub started_fresh: bool,
    /// Sum of rewards.
    pub total_reward: f64,
    /// Average reward per step (figure 5a).
    pub average_reward: f64,
    /// Steps with a wall contact.
    pub contacts: usize,
    /// Passes through the course in this episode.
    pub passes: usize,
    /// Episodes since the last episode with a wall contact (figure 5c).
    pub episodes_since_contact: usize,
    /// sigma of eq. 21.
    pub sigma: f64,
    /// The layer trained in this episode's last iteration (hierarchical runs).
    pub layer: Option<usize>,
    /// |eta| of the last iteration.
    pub eta_norm: Option<f64>,
    /// Effective number of stored trajectories (Kish) of the last iteration.
    pub effective_trajectories: Option<f64>,
    /// Policy-improvement iterations of this episode whose critic failed (singular or
    /// ill-conditioned A); their update was skipped.
    #[serde(default)]
    pub failed_iterations: usize,
    /// The policy parameters after the episode (for the hierarchical policy: the tree's
    /// parameters, layer by layer).
    pub theta: Vec<f64>,
    /// The effective leaf coefficients Theta (hierarchical runs only).
    pub leaf_theta: Vec<f64>,
    /// Seconds spent on the episode (collection and learning); not part of the results.
    pub seconds: f64,
}

/// The test of the final policy (Table 1's success criterion).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Passes completed before the first wall contact (the test stops at two passes).
    pub passes: usize,
    /// Whether the test met a wall.
    pub contact: bool,
    /// Steps the test ran.
    pub steps: usize,
}

/// One finished learning run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Experiment name (`table1`, ...).
    pub experiment: String,
    /// Method name (`off-nac`, ...).
    pub method: String,
    /// Run index i.
    pub run: usize,
    /// The run's seed, drawn from the master seed and i.
    pub seed: u64,
    /// The settings the run used.
    pub settings: serde_json::Value,
    /// The learning curve.
    pub episodes: Vec<EpisodeRow>,
    /// The first episode with a pass, if any.
    pub first_pass_episode: Option<usize>,
    /// The test of the final policy.
    pub evaluation: Evaluation,
    /// Whether the run succeeded by the experiment's criterion.
    pub success: bool,
    /// Seconds the run took; not part of the results.
    pub seconds: f64,
}

/// The directory of one method of one experiment.
pub fn method_dir(out: &Path, experiment: &str, method: &str) -> PathBuf {
    out.join(experiment).join(method)
}

/// The JSON file of one run.
pub fn run_path(out: &Path, experiment: &str, method: &str, run: usize) -> PathBuf {
    method_dir(out, experiment, method).join(format!("run-{run:03}.json"))
}

/// Whether the run is already on disk.
pub fn is_finished(out: &Path, experiment: &str, method: &str, run: usize) -> bool {
    run_path(out, experiment, method, run).is_file()
}

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .context("a file path has a parent directory")?;
    fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}",
        path.file_name().and_then(|n| n.to_str()).unwrap_or("file"),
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

/// Writes a finished run: its CSV first, then its JSON (the JSON marks the run finished).
pub fn save_run(out: &Path, record: &RunRecord) -> Result<()> {
    let json_path = run_path(out, &record.experiment, &record.method, record.run);
    let csv_path = json_path.with_extension("csv");
    write_atomic(&csv_path, &episodes_csv(record)?)?;
    write_atomic(&json_path, &serde_json::to_vec_pretty(record)?)?;
    Ok(())
}

/// The learning curve as CSV, one row per episode, theta spread over columns.
pub fn episodes_csv(record: &RunRecord) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let dim = record.episodes.first().map_or(0, |e| e.theta.len());
    let leaves = record.episodes.first().map_or(0, |e| e.leaf_theta.len());
    let mut header: Vec<String> = [
        "episode",
        "steps",
        "started_fresh",
        "total_reward",
        "average_reward",
        "contacts",
        "passes",
        "episodes_since_contact",
        "sigma",
        "layer",
        "eta_norm",
        "effective_trajectories",
        "failed_iterations",
        "seconds",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    header.extend((0..dim).map(|i| format!("theta_{i}")));
    header.extend((0..leaves).map(|i| format!("leaf_theta_{}", i + 1)));
    w.write_record(&header)?;
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    for e in &record.episodes {
        let mut row = vec![
            e.episode.to_string(),
            e.steps.to_string(),
            e.started_fresh.to_string(),
            e.total_reward.to_string(),
            e.average_reward.to_string(),
            e.contacts.to_string(),
            e.passes.to_string(),
            e.episodes_since_contact.to_string(),
            e.sigma.to_string(),
            e.layer.map_or(String::new(), |l| l.to_string()),
            opt(e.eta_norm),
            opt(e.effective_trajectories),
            e.failed_iterations.to_string(),
            e.seconds.to_string(),
        ];
        row.extend(e.theta.iter().map(|x| x.to_string()));
        row.extend(e.leaf_theta.iter().map(|x| x.to_string()));
        w.write_record(&row)?;
    }
    Ok(w.into_inner()?)
}

/// Every finished run of one method, in run order.
pub fn load_runs(out: &Path, experiment: &str, method: &str) -> Result<Vec<RunRecord>> {
    let dir = method_dir(out, experiment, method);
    let mut runs = Vec::new();
    if !dir.is_dir() {
        return Ok(runs);
    }
    let mut paths: Vec<PathBuf> = fs::read_dir(&dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().is_some_and(|x| x == "json")
                && p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("run-"))
        })
        .collect();
    paths.sort();
    for p in paths {
        let bytes = fs::read(&p).with_context(|| format!("reading {}", p.display()))?;
        let record: RunRecord =
            serde_json::from_slice(&bytes).with_context(|| format!("parsing {}", p.display()))?;
        runs.push(record);
    }
    Ok(runs)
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
