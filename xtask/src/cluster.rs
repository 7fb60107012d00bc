//! A run inside a Slurm job: the share of the runs from the array task's variables when
//! `--shard` is absent, and the worker threads from `SLURM_CPUS_PER_TASK` when `--jobs` is.
//!
//! Array task k of an array with indices `min, min + step, ..., min + (count - 1) step` takes
//! share `(k - min) / step + 1` of `count`, so the tasks of `--array=0-3` take the shares
//! 1/4 to 4/4 and every run belongs to exactly one task. Only regular ranges are accepted: a
//! task whose variables do not describe one (a list such as `--array=1,3,7`, a variable
//! missing or not a number, an index off the range) stops the command before any work, since
//! a wrong share would silently leave runs out or compute them twice.
//!
//! The variables are read through a lookup function, so the rules are tested on explicit maps
//! and never on the process environment.

use anyhow::{Context, Result, bail};

use crate::store::Shard;

/// The variables of an array task that determine its share.
pub const ARRAY_VARIABLES: [&str; 4] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_STEP",
    "SLURM_ARRAY_TASK_COUNT",
];

/// The largest index of the array; checked against the others when Slurm sets it.
const ARRAY_MAX: &str = "SLURM_ARRAY_TASK_MAX";

/// The CPUs Slurm gives each task (set when the job asks with `--cpus-per-task`).
const CPUS_PER_TASK: &str = "SLURM_CPUS_PER_TASK";

/// The share of an array task, with the variables it came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ArrayShare {
    /// The share the task computes.
    pub shard: Shard,
    /// `SLURM_ARRAY_TASK_ID`.
    pub id: u64,
    /// `SLURM_ARRAY_TASK_MIN`.
    pub min: u64,
    /// `SLURM_ARRAY_TASK_STEP`.
    pub step: u64,
    /// `SLURM_ARRAY_TASK_COUNT`.
    pub count: u64,
    /// The last index, `min + (count - 1) step`.
    pub max: u64,
}

impl std::fmt::Display for ArrayShare {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "shard {}/{} from Slurm array task {} of {}-{}",
            self.shard.index, self.shard.count, self.id, self.min, self.max
        )?;
        if self.step != 1 {
            write!(f, ":{}", self.step)?;
        }
        Ok(())
    }
}

/// The share of the Slurm array task described by `var` (a lookup of environment variables),
/// or `None` outside an array task (none of the variables set). A partial or inconsistent set
/// is an error that names the variables and their values.
pub fn array_share(var: impl Fn(&str) -> Option<String>) -> Result<Option<ArrayShare>> {
    let values: Vec<Option<String>> = ARRAY_VARIABLES.iter().map(|name| var(name)).collect();
    if values.iter().all(Option::is_none) {
        return Ok(None);
    }
    let described = || {
        ARRAY_VARIABLES
            .iter()
            .chain(std::iter::once(&ARRAY_MAX))
            .map(|name| format!("{name}={}", var(name).unwrap_or_else(|| "(unset)".into())))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let mut numbers = [0u64; 4];
    for ((name, value), number) in ARRAY_VARIABLES.iter().zip(&values).zip(&mut numbers) {
        let Some(value) = value else {
            bail!(
                "inconsistent Slurm array variables: {name} is unset ({}); pass --shard I/N to choose the share yourself",
                described()
            );
        };
        *number = value.trim().parse().with_context(|| {
            format!(
                "inconsistent Slurm array variables: {name}={value} is not a non-negative integer ({})",
                described()
            )
        })?;
    }
    let [id, min, step, count] = numbers;
    let inconsistent = |why: String| -> Result<Option<ArrayShare>> {
        bail!(
            "inconsistent Slurm array variables: {why} ({}); submit a regular range such as --array=0-3, or pass --shard I/N",
            described()
        )
    };
    if step == 0 || count == 0 {
        return inconsistent("the step and the count must be at least 1".into());
    }
    if id < min || (id - min) % step != 0 {
        return inconsistent(format!(
            "task {id} is not min {min} plus a multiple of the step {step}"
        ));
    }
    let position = (id - min) / step;
    if position >= count {
        return inconsistent(format!(
            "task {id} is past the last of {count} tasks from {min} by {step}"
        ));
    }
    let Some(last) = (count - 1)
        .checked_mul(step)
        .and_then(|span| span.checked_add(min))
    else {
        return inconsistent(format!("{count} tasks from {min} by {step} overflow"));
    };
    if let Some(max) = var(ARRAY_MAX)
        && max.trim().parse::<u64>().ok() != Some(last)
    {
        return inconsistent(format!(
            "{count} tasks from {min} by {step} do not end at {ARRAY_MAX}={max}: the array is not a regular range"
        ));
    }
    let shard = Shard {
        index: usize::try_from(position + 1).context("the array task's position")?,
        count: usize::try_from(count).context("the array's task count")?,
    };
    Ok(Some(ArrayShare {
        shard,
        id,
        min,
        step,
        count,
        max: last,
    }))
}

/// The CPUs per task that Slurm gives the job, or `None` when `SLURM_CPUS_PER_TASK` is unset.
pub fn cpus_per_task(var: impl Fn(&str) -> Option<String>) -> Result<Option<usize>> {
    let Some(value) = var(CPUS_PER_TASK) else {
        return Ok(None);
    };
    match value.trim().parse::<usize>() {
        Ok(0) | Err(_) => {
            bail!("{CPUS_PER_TASK}={value} is not a positive number of CPUs; pass --jobs N")
        }
        Ok(n) => Ok(Some(n)),
    }
}

/// The process environment as a lookup for [`array_share`] and [`cpus_per_task`].
pub fn process_environment(name: &str) -> Option<String> {
    std::env::var(name).ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn lookup(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let map: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |name| map.get(name).cloned()
    }

    /// The variables Slurm sets for task `id` of `--array=min-max:step`.
    fn task(id: u64, min: u64, max: u64, step: u64) -> Vec<(&'static str, String)> {
        vec![
            ("SLURM_ARRAY_TASK_ID", id.to_string()),
            ("SLURM_ARRAY_TASK_MIN", min.to_string()),
            ("SLURM_ARRAY_TASK_MAX", max.to_string()),
            ("SLURM_ARRAY_TASK_STEP", step.to_string()),
            (
                "SLURM_ARRAY_TASK_COUNT",
                ((max - min) / step + 1).to_string(),
            ),
        ]
    }

    fn share_of(vars: &[(&'static str, String)]) -> Result<Option<ArrayShare>> {
        let pairs: Vec<(&str, &str)> = vars.iter().map(|(k, v)| (*k, v.as_str())).collect();
        array_share(lookup(&pairs))
    }

    #[test]
    fn outside_an_array_there_is_no_share() {
        assert_eq!(array_share(lookup(&[])).unwrap(), None);
        // A plain (non-array) job sets other Slurm variables only.
        let plain = lookup(&[("SLURM_JOB_ID", "17"), ("SLURM_CPUS_PER_TASK", "2")]);
        assert_eq!(array_share(plain).unwrap(), None);
    }

    #[test]
    fn the_tasks_of_a_range_take_the_shares_in_order() {
        for id in 0..4 {
            let s = share_of(&task(id, 0, 3, 1)).unwrap().unwrap();
            assert_eq!(
                s.shard,
                Shard {
                    index: id as usize + 1,
                    count: 4
                }
            );
        }
        // --array=5-17:4 is 5, 9, 13, 17.
        let ids = [5, 9, 13, 17];
        for (position, id) in ids.into_iter().enumerate() {
            let s = share_of(&task(id, 5, 17, 4)).unwrap().unwrap();
            assert_eq!(
                s.shard,
                Shard {
                    index: position + 1,
                    count: 4
                }
            );
        }
        let s = share_of(&task(13, 5, 17, 4)).unwrap().unwrap();
        assert_eq!(
            s.to_string(),
            "shard 3/4 from Slurm array task 13 of 5-17:4"
        );
        let s = share_of(&task(2, 1, 4, 1)).unwrap().unwrap();
        assert_eq!(s.to_string(), "shard 2/4 from Slurm array task 2 of 1-4");
    }

    #[test]
    fn every_run_belongs_to_exactly_one_task() {
        let shards: Vec<Shard> = (3..=10)
            .map(|id| share_of(&task(id, 3, 10, 1)).unwrap().unwrap().shard)
            .collect();
        for run in 0..40 {
            assert_eq!(shards.iter().filter(|s| s.contains(run)).count(), 1);
        }
    }

    #[test]
    fn the_maximum_is_optional() {
        let vars: Vec<_> = task(2, 0, 3, 1)
            .into_iter()
            .filter(|(k, _)| *k != ARRAY_MAX)
            .collect();
        assert_eq!(share_of(&vars).unwrap().unwrap().shard.index, 3);
    }

    fn refused(vars: &[(&'static str, String)], words: &str) {
        let message = format!("{:#}", share_of(vars).unwrap_err());
        assert!(
            message.contains("inconsistent Slurm array variables") && message.contains(words),
            "{message}"
        );
    }

    fn with(
        mut vars: Vec<(&'static str, String)>,
        name: &str,
        value: Option<&str>,
    ) -> Vec<(&'static str, String)> {
        vars.retain(|(k, _)| *k != name);
        if let Some(v) = value {
            let name = ARRAY_VARIABLES
                .iter()
                .chain(std::iter::once(&ARRAY_MAX))
                .find(|n| **n == name)
                .unwrap();
            vars.push((name, v.to_string()));
        }
        vars
    }

    #[test]
    fn a_missing_variable_is_refused_and_named() {
        for name in ARRAY_VARIABLES {
            refused(
                &with(task(1, 0, 3, 1), name, None),
                &format!("{name} is unset"),
            );
        }
    }

    #[test]
    fn a_value_that_is_not_a_number_is_refused() {
        refused(
            &with(task(1, 0, 3, 1), "SLURM_ARRAY_TASK_ID", Some("one")),
            "SLURM_ARRAY_TASK_ID=one is not",
        );
        refused(
            &with(task(1, 0, 3, 1), "SLURM_ARRAY_TASK_MIN", Some("-1")),
            "SLURM_ARRAY_TASK_MIN=-1 is not",
        );
    }

    #[test]
    fn an_index_off_the_range_is_refused() {
        // Past the last task, and below the first.
        refused(
            &with(task(1, 0, 3, 1), "SLURM_ARRAY_TASK_ID", Some("7")),
            "past the last",
        );
        refused(
            &with(task(4, 4, 7, 1), "SLURM_ARRAY_TASK_MIN", Some("5")),
            "not min 5",
        );
        // Between two steps.
        refused(
            &with(task(5, 5, 17, 4), "SLURM_ARRAY_TASK_ID", Some("7")),
            "multiple of the step 4",
        );
        // No step, no tasks.
        refused(
            &with(task(1, 0, 3, 1), "SLURM_ARRAY_TASK_STEP", Some("0")),
            "at least 1",
        );
        refused(
            &with(task(1, 0, 3, 1), "SLURM_ARRAY_TASK_COUNT", Some("0")),
            "at least 1",
        );
    }

    #[test]
    fn a_range_past_the_integers_is_refused() {
        let vars = vec![
            ("SLURM_ARRAY_TASK_ID", "0".to_string()),
            ("SLURM_ARRAY_TASK_MIN", "0".to_string()),
            ("SLURM_ARRAY_TASK_STEP", u64::MAX.to_string()),
            ("SLURM_ARRAY_TASK_COUNT", "3".to_string()),
        ];
        refused(&vars, "overflow");
    }

    #[test]
    fn an_irregular_list_is_refused() {
        // --array=1,3,7: three tasks between 1 and 7, which no single step describes.
        let vars = vec![
            ("SLURM_ARRAY_TASK_ID", "3".to_string()),
            ("SLURM_ARRAY_TASK_MIN", "1".to_string()),
            ("SLURM_ARRAY_TASK_MAX", "7".to_string()),
            ("SLURM_ARRAY_TASK_STEP", "1".to_string()),
            ("SLURM_ARRAY_TASK_COUNT", "3".to_string()),
        ];
        refused(&vars, "not a regular range");
        refused(
            &with(vars, "SLURM_ARRAY_TASK_STEP", Some("2")),
            "not a regular range",
        );
    }

    #[test]
    fn cpus_per_task_sets_the_jobs_and_nonsense_is_refused() {
        assert_eq!(cpus_per_task(lookup(&[])).unwrap(), None);
        assert_eq!(
            cpus_per_task(lookup(&[("SLURM_CPUS_PER_TASK", "8")])).unwrap(),
            Some(8)
        );
        for bad in ["0", "two", ""] {
            let e = cpus_per_task(lookup(&[("SLURM_CPUS_PER_TASK", bad)])).unwrap_err();
            assert!(e.to_string().contains("SLURM_CPUS_PER_TASK"), "{e}");
        }
    }
}
