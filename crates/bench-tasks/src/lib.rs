//! The crank course and the experiment definitions of the paper's section 4.
//!
//! [`CrankTask`] puts the snake robot of `cpg-snake` into the [`CrankCourse`] of figure 3 with
//! the paper's episode rules: 3000-step episodes, a start state (from a
//! [`StartDistribution`]) in the first episode and after a stuck one, otherwise the episode
//! continues where the last one ended; reward -1 for running into a wall, which ends the
//! episode ([`WallRule`]); after a pass through the exit the robot starts the course again.
//! [`calibration`] holds the paper's published policies (eq. 28-30) and two hand-written
//! controllers used to calibrate the simulator. `docs/simulator.md` has the reasons.
//!
//! ```
//! use bench_tasks::{CrankConfig, CrankTask};
//!
//! let mut task = CrankTask::new(CrankConfig::default(), 7)?;
//! let begin = task.begin_episode()?;
//! assert!(begin.from_start);
//! let (d, nu) = (begin.observation.d, begin.observation.nu);
//! assert!(d > 0.5 && (0.0..std::f64::consts::TAU).contains(&nu));
//! for _ in 0..100 {
//!     let out = task.step(0)?; // omega0 only: straight up the first corridor
//!     assert_eq!(out.reward, 0.0);
//!     assert!(out.end.is_none());
//! }
//! # Ok::<(), bench_tasks::TaskError>(())
//! ```

pub mod calibration;
mod course;
mod error;
pub mod experiments;
pub mod learning;
mod start;
pub mod statistics;
mod task;

pub use course::{BACK_WALL_Y, CrankCourse, ENTRY_Y, EXIT_X, EXIT_Y};
pub use cpg_snake::{Observation, Point, Segment, SnakeParams, StartPose};
pub use error::TaskError;
pub use start::StartDistribution;
pub use task::{CrankConfig, CrankTask, EpisodeBegin, EpisodeEnd, Outcome, TaskSnapshot, WallRule};
