//! The catalogue of the paper's comparisons: which methods make up each table, the paper's
//! reference numbers, the claim each table supports, the default numbers of runs and
//! episodes, and the seed stream of each experiment. Everything a command line, a report or a figure needs to know about an
//! experiment is here, typed, once.

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One of the paper's comparisons (section 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Experiment {
    /// Section 4.2, Table 1 and figure 5: off-NAC against on-NAC.
    Table1,
    /// Section 4.2, Table 2 and figure 6: off-NAC_0 against off-NAC_2 (exploration).
    Table2,
    /// Section 4.3, Table 4 and figure 7: hierarchical against flat 32-parameter off-NAC.
    Table4,
}

/// A learning method of one of the paper's comparisons. Serialised as its
/// [`name`](Method::name).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Method {
    /// Table 1: off-NAC, sigma = 0, K = 10, K0 = 0.
    OffNac,
    /// Table 1: on-NAC (Peters and Schaal 2008), LSTD-Q(lambda) with forgetting factor
    /// beta = [`DEFAULT_BETA`](super::DEFAULT_BETA) (tuned for on-NAC).
    OnNac,
    /// Table 1, an extra row: on-NAC without forgetting (beta = 0), the unbiased form that
    /// uses the current episode only.
    #[cfg_attr(feature = "serde", serde(rename = "on-nac-beta0"))]
    OnNacUnbiased,
    /// Table 2: off-NAC_0, sigma = 0, from theta0 ~ U[39, 41]^4.
    OffNac0,
    /// Table 2: off-NAC_2, sigma = 2 / (1 + n / 100), from theta0 ~ U[39, 41]^4.
    OffNac2,
    /// Table 4: hierarchical off-NAC on the 32 leaves of Table 3 (N = 5).
    Hierarchical,
    /// Table 4: flat 32-parameter off-NAC (eq. 33).
    Flat32,
}

/// What the paper reports for a method: successful runs out of 10 and the mean number of
/// episodes to the first pass (`None` where the paper gives no number).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PaperResult {
    /// Successful runs out of [`PAPER_RUNS`].
    pub successes: Option<usize>,
    /// Mean episodes to the first pass.
    pub mean_first_pass: Option<f64>,
}

/// The number of runs per method in the paper's tables.
pub const PAPER_RUNS: usize = 10;

/// Runs per method of a full reproduction: twice the paper's [`PAPER_RUNS`], so that a success
/// rate's Wilson 95 % interval is about 0.3 wide rather than 0.45.
pub const HEADLINE_RUNS: usize = 20;

/// Which run a learning-curve figure shows (figure 5: a typical off-NAC run and the best
/// on-NAC run).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FigureRun {
    /// The run with the earliest first pass.
    Best,
    /// The run with the median first pass.
    Typical,
}

/// One method's row in an experiment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Entry {
    /// The method.
    pub method: Method,
    /// Its label in tables and figures.
    pub label: &'static str,
    /// The paper's numbers.
    pub paper: PaperResult,
    /// Which run its learning-curve figure shows.
    pub figure_run: FigureRun,
}

/// One of the paper's claims: "X is better than Y", one per experiment. The comparison
/// reads it on the per-run order of [`RunResult::score`](super::scoring::RunResult::score).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Claim {
    /// The claim in words.
    pub statement: &'static str,
    /// X, the method the paper finds better.
    pub better: Method,
    /// Y.
    pub worse: Method,
}

/// How many runs of how many learning episodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Scale {
    /// Runs per method.
    pub runs: usize,
    /// Learning episodes per run.
    pub episodes: usize,
}

impl Scale {
    /// The most runs per method a plan may have: a thousand times the paper's ten. A plan
    /// holds every run's settings, so a larger one takes gigabytes before the first run.
    pub const MAX_RUNS: usize = 10_000;
    /// The most learning episodes per run: a run keeps every episode's record in memory
    /// (theta and the critic's diagnostics), about a kilobyte for the tree's 62 parameters.
    pub const MAX_EPISODES: usize = 1_000_000;

    /// The scale if both numbers lie in 1 ..= their bound.
    pub fn checked(self) -> Result<Scale, super::ExperimentError> {
        for (what, value, max) in [
            ("runs", self.runs, Self::MAX_RUNS),
            ("episodes", self.episodes, Self::MAX_EPISODES),
        ] {
            if value == 0 || value > max {
                return Err(super::ExperimentError::Scale { what, value, max });
            }
        }
        Ok(self)
    }
}

/// The seed stream of the sweep of `cargo xtask sweep` (an offset apart from every
/// experiment's, so that its runs never share seeds with a table's).
pub const SWEEP_SEED_STREAM: u64 = 7 << 32;

/// The master seed of the sealed seed set (`docs/protocol.md`): the seeds of the final
/// verdicts, used once, after the protocol's tuning. 2026 and 2027 are validation sets.
pub const SEALED_MASTER_SEED: u64 = 2028;

/// The seed stream of the reuse study (store size K and iterations M on Tables 1 and 4).
pub const REUSE_SEED_STREAM: u64 = 9 << 32;

/// The seed stream of the study of Table 4's mechanism (the flat policy's alpha, the
/// split-half agreement of eta, saturation).
pub const MECHANISM_SEED_STREAM: u64 = 10 << 32;

/// The seed stream of the training runs of `cargo xtask tune`: apart from every experiment's,
/// so that the constants are chosen on seeds the tables (the held-out evaluation) never use.
pub const TUNE_SEED_STREAM: u64 = 8 << 32;

const TABLE1: [Entry; 3] = [
    Entry {
        method: Method::OffNac,
        label: "off-NAC",
        paper: PaperResult {
            successes: Some(10),
            mean_first_pass: Some(20.6),
        },
        figure_run: FigureRun::Typical,
    },
    Entry {
        method: Method::OnNac,
        label: "on-NAC, beta = 0.9",
        paper: PaperResult {
            successes: Some(7),
            mean_first_pass: Some(145.7),
        },
        figure_run: FigureRun::Best,
    },
    Entry {
        method: Method::OnNacUnbiased,
        label: "on-NAC, beta = 0",
        paper: PaperResult {
            successes: None,
            mean_first_pass: None,
        },
        figure_run: FigureRun::Best,
    },
];

const TABLE2: [Entry; 2] = [
    Entry {
        method: Method::OffNac0,
        label: "off-NAC_0 (sigma = 0)",
        paper: PaperResult {
            successes: Some(7),
            mean_first_pass: Some(170.0),
        },
        figure_run: FigureRun::Typical,
    },
    Entry {
        method: Method::OffNac2,
        label: "off-NAC_2 (sigma = 2/(1+n/100))",
        paper: PaperResult {
            successes: Some(9),
            mean_first_pass: Some(99.4),
        },
        figure_run: FigureRun::Typical,
    },
];

const TABLE4: [Entry; 2] = [
    Entry {
        method: Method::Hierarchical,
        label: "hierarchical off-NAC",
        paper: PaperResult {
            successes: Some(8),
            mean_first_pass: Some(54.0),
        },
        figure_run: FigureRun::Typical,
    },
    Entry {
        method: Method::Flat32,
        label: "flat 32-parameter off-NAC",
        paper: PaperResult {
            successes: Some(0),
            mean_first_pass: None,
        },
        figure_run: FigureRun::Best,
    },
];

const SUCCESS_RULE: &str = "after learning, the final policy passes the course twice without a wall contact (test of up to 40,000 steps)";

impl Experiment {
    /// Every experiment, in the paper's order.
    pub const ALL: [Experiment; 3] = [Experiment::Table1, Experiment::Table2, Experiment::Table4];

    /// The short name used for directories and files.
    pub fn name(self) -> &'static str {
        match self {
            Experiment::Table1 => "table1",
            Experiment::Table2 => "table2",
            Experiment::Table4 => "table4",
        }
    }

    /// The experiment of a short name.
    pub fn from_name(name: &str) -> Option<Experiment> {
        Experiment::ALL.into_iter().find(|e| e.name() == name)
    }

    /// What it compares.
    pub fn title(self) -> &'static str {
        match self {
            Experiment::Table1 => "off-NAC against on-NAC (section 4.2, Table 1)",
            Experiment::Table2 => {
                "off-NAC_0 against off-NAC_2 from theta0 ~ U[39,41]^4 (section 4.2, Table 2)"
            }
            Experiment::Table4 => {
                "hierarchical against flat 32-parameter off-NAC (section 4.3, Table 4)"
            }
        }
    }

    /// The file name of its learning-curve figure and the paper's figure it mirrors.
    pub fn figure(self) -> (&'static str, &'static str) {
        match self {
            Experiment::Table1 => ("figure5", "Figure 5"),
            Experiment::Table2 => ("figure6", "Figure 6"),
            Experiment::Table4 => ("figure7", "Figure 7"),
        }
    }

    /// The success criterion in words.
    pub fn success_rule(self) -> &'static str {
        match self {
            Experiment::Table1 | Experiment::Table2 => SUCCESS_RULE,
            Experiment::Table4 => {
                "after 100 episodes, the final policy passes the course twice without a wall contact (test of up to 40,000 steps)"
            }
        }
    }

    /// The claim the experiment tests.
    pub fn claim(self) -> Claim {
        match self {
            Experiment::Table1 => Claim {
                statement: "off-NAC learns more reliably and faster than on-NAC (Table 1)",
                better: Method::OffNac,
                worse: Method::OnNac,
            },
            Experiment::Table2 => Claim {
                statement: "exploration (off-NAC_2) helps off-NAC from a poor start (Table 2)",
                better: Method::OffNac2,
                worse: Method::OffNac0,
            },
            Experiment::Table4 => Claim {
                statement: "the hierarchical policy learns where the flat 32-parameter one does not (Table 4)",
                better: Method::Hierarchical,
                worse: Method::Flat32,
            },
        }
    }

    /// Its methods, in table order.
    pub fn entries(self) -> &'static [Entry] {
        match self {
            Experiment::Table1 => &TABLE1,
            Experiment::Table2 => &TABLE2,
            Experiment::Table4 => &TABLE4,
        }
    }

    /// [`HEADLINE_RUNS`] runs of the paper's numbers of episodes (Table 4: 100 episodes).
    pub fn full_scale(self) -> Scale {
        match self {
            Experiment::Table1 | Experiment::Table2 => Scale {
                runs: HEADLINE_RUNS,
                episodes: 500,
            },
            Experiment::Table4 => Scale {
                runs: HEADLINE_RUNS,
                episodes: 100,
            },
        }
    }

    /// The quick form: 3 runs and far fewer episodes, enough to see each method learn.
    pub fn quick_scale(self) -> Scale {
        let episodes = match self {
            Experiment::Table1 => 100,
            Experiment::Table2 => 200,
            Experiment::Table4 => 40,
        };
        Scale { runs: 3, episodes }
    }

    /// The offset of the experiment's seed streams (see [`Experiment::run_seed`]).
    pub fn seed_stream(self) -> u64 {
        match self {
            Experiment::Table1 => 1 << 32,
            Experiment::Table2 => 2 << 32,
            Experiment::Table4 => 4 << 32,
        }
    }

    /// The seed of run `run`: see [`run_seed`]. Every method of an experiment starts run i
    /// from the same seed, hence the same theta_0 and start states (the paper's paired
    /// comparison).
    pub fn run_seed(self, master: u64, run: usize) -> u64 {
        run_seed(master, self.seed_stream(), run)
    }
}

/// The seed of run `run` in the seed streams starting at `stream`: the first number of the
/// master seed's ChaCha8 stream `stream + run`.
pub fn run_seed(master: u64, stream: u64, run: usize) -> u64 {
    let mut rng = ChaCha8Rng::seed_from_u64(master);
    rng.set_stream(stream + run as u64);
    rng.next_u64()
}

impl Method {
    /// Every method.
    pub const ALL: [Method; 7] = [
        Method::OffNac,
        Method::OnNac,
        Method::OnNacUnbiased,
        Method::OffNac0,
        Method::OffNac2,
        Method::Hierarchical,
        Method::Flat32,
    ];

    /// The short name used in file names.
    pub fn name(self) -> &'static str {
        match self {
            Method::OffNac => "off-nac",
            Method::OnNac => "on-nac",
            Method::OnNacUnbiased => "on-nac-beta0",
            Method::OffNac0 => "off-nac0",
            Method::OffNac2 => "off-nac2",
            Method::Hierarchical => "hierarchical",
            Method::Flat32 => "flat32",
        }
    }

    /// The method of a short name.
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }

    /// The experiment the method belongs to.
    pub fn experiment(self) -> Experiment {
        match self {
            Method::OffNac | Method::OnNac | Method::OnNacUnbiased => Experiment::Table1,
            Method::OffNac0 | Method::OffNac2 => Experiment::Table2,
            Method::Hierarchical | Method::Flat32 => Experiment::Table4,
        }
    }

    /// The method's row in its experiment: its label, the paper's numbers, its figure run.
    pub fn entry(self) -> &'static Entry {
        self.experiment()
            .entries()
            .iter()
            .find(|e| e.method == self)
            .expect("every method is an entry of its experiment (tested)")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_method_is_in_exactly_its_experiment() {
        for method in Method::ALL {
            for experiment in Experiment::ALL {
                let listed = experiment.entries().iter().any(|e| e.method == method);
                assert_eq!(listed, method.experiment() == experiment, "{method:?}");
            }
            assert_eq!(Method::from_name(method.name()), Some(method));
            assert_eq!(method.entry().method, method);
        }
        for experiment in Experiment::ALL {
            assert_eq!(Experiment::from_name(experiment.name()), Some(experiment));
        }
        assert_eq!(Experiment::from_name("table3"), None);
    }

    #[test]
    fn each_claim_compares_two_methods_of_its_own_experiment() {
        let mut statements = Vec::new();
        for experiment in Experiment::ALL {
            let claim = experiment.claim();
            assert_ne!(claim.better, claim.worse);
            for method in [claim.better, claim.worse] {
                assert_eq!(method.experiment(), experiment, "{method:?}");
            }
            // The statement names the table it is about.
            let table = format!("(Table {})", &experiment.name()[5..]);
            assert!(claim.statement.ends_with(&table), "{}", claim.statement);
            statements.push(claim.statement);
        }
        statements.dedup();
        assert_eq!(statements.len(), 3);
    }

    #[test]
    fn seed_streams_are_disjoint_for_a_million_runs() {
        let mut streams: Vec<u64> = Experiment::ALL.iter().map(|e| e.seed_stream()).collect();
        streams.push(SWEEP_SEED_STREAM);
        streams.push(TUNE_SEED_STREAM);
        streams.push(REUSE_SEED_STREAM);
        streams.push(MECHANISM_SEED_STREAM);
        streams.sort();
        for pair in streams.windows(2) {
            assert!(pair[1] - pair[0] >= 1 << 20);
        }
        // Paired comparison: the seed depends on the experiment and the run only.
        assert_eq!(
            Experiment::Table1.run_seed(5, 3),
            run_seed(5, Experiment::Table1.seed_stream(), 3)
        );
        assert_ne!(
            Experiment::Table1.run_seed(5, 3),
            Experiment::Table2.run_seed(5, 3)
        );
    }
}
