//! `cargo xtask test`: every test of the project, in stages. The Rust stage is
//! `cargo test --workspace --release`; the other stages are scripts under `scripts/` that set
//! up what they need on a fresh machine (a workspace of downstream crates with its own target
//! folder, a Python virtual environment under `target/`, a headless Chromium) and start and
//! stop their own services.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::ValueEnum;

/// A stage of the test suite.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Stage {
    /// `cargo test --workspace --release`: unit, property, integration and doc tests.
    Rust,
    /// `scripts/test-downstream.sh`: each library crate as a dependency of a crate outside the
    /// workspace, against published dependencies only, and `cargo package` of all five.
    Downstream,
    /// `scripts/test-python.sh`: the Python package (Gymnasium environment, numpy critics).
    Python,
    /// `scripts/test-browser.sh`: the replay page in headless Chromium.
    Browser,
    /// `scripts/test-slurm.sh`: the reproduction as a Slurm job array on a single-node Slurm
    /// that the script starts and stops.
    Slurm,
}

impl Stage {
    /// Every stage, in the order they run.
    pub const ALL: [Stage; 5] = [
        Stage::Rust,
        Stage::Downstream,
        Stage::Python,
        Stage::Browser,
        Stage::Slurm,
    ];

    fn name(self) -> &'static str {
        match self {
            Stage::Rust => "rust",
            Stage::Downstream => "downstream",
            Stage::Python => "python",
            Stage::Browser => "browser",
            Stage::Slurm => "slurm",
        }
    }

    fn command(self, root: &Path) -> Command {
        let script = |name: &str| {
            let mut c = Command::new("bash");
            c.arg(root.join("scripts").join(name));
            c
        };
        match self {
            Stage::Rust => {
                let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
                c.args(["test", "--workspace", "--release"]);
                c
            }
            Stage::Downstream => script("test-downstream.sh"),
            Stage::Python => script("test-python.sh"),
            Stage::Browser => script("test-browser.sh"),
            Stage::Slurm => script("test-slurm.sh"),
        }
    }
}

/// Runs `stages` (every stage when empty) from the repository root, stopping at the first
/// that fails.
pub fn run(stages: &[Stage]) -> Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .context("xtask lives in the repository root")?;
    let stages = if stages.is_empty() {
        &Stage::ALL[..]
    } else {
        stages
    };
    let mut done = Vec::new();
    for &stage in stages {
        println!("== test stage {}", stage.name());
        let clock = Instant::now();
        let status = stage
            .command(root)
            .current_dir(root)
            .status()
            .with_context(|| format!("starting the {} stage", stage.name()))?;
        let seconds = clock.elapsed().as_secs_f64();
        if !status.success() {
            bail!(
                "test stage {} failed ({status}) after {seconds:.0} s; stages passed before it: {}",
                stage.name(),
                if done.is_empty() {
                    "none".to_string()
                } else {
                    done.join(", ")
                }
            );
        }
        done.push(format!("{} ({seconds:.0} s)", stage.name()));
    }
    println!("== every test stage passed: {}", done.join(", "));
    Ok(())
}
