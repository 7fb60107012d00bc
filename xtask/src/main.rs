//! `cargo xtask`: the project's command line. It is glue: argument parsing and wiring, with
//! the real work in the library crates.

use anyhow::Result;
use clap::{Parser, Subcommand};

/// Command line of the off-policy NAC reproduction.
#[derive(Parser)]
#[command(name = "xtask", about = "Reproduce the experiments of \"Off-Policy Natural Actor-Critic\"")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the paper's experiments and write tables and figures.
    Reproduce {
        /// Run the short form (fewer runs and episodes, clearly labelled as quick).
        #[arg(long)]
        quick: bool,
    },
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Reproduce { quick } => reproduce(quick),
    }
}

fn reproduce(quick: bool) -> Result<()> {
    let label = if quick { "quick" } else { "full" };
    println!("off-nac reproduction ({label})");
    println!("The experiments are not wired up yet; what exists so far:");
    println!("  lstdq       least-squares critics (Algorithm 1, section 2.4, Appendix D)");
    println!("Run the test suite with: cargo test --workspace --release");
    Ok(())
}
