//! The shard of a Slurm array task (`hitch campaign FILE --shard slurm`): read from the
//! variables Slurm sets in each task of `sbatch --array`, so that the job script needs no
//! arithmetic and cannot get the shard count wrong.
//!
//! Task `SLURM_ARRAY_TASK_ID` of an array `MIN-MAX[:STEP]` of `SLURM_ARRAY_TASK_COUNT` tasks is
//! shard `(ID − MIN) / STEP` of `COUNT`; an array that is not such a range (`--array=1,4,9`)
//! cannot name its shards and is refused, as are missing, unreadable or inconsistent variables,
//! each by name with its value. `SLURM_CPUS_PER_TASK`, when set, is the task's thread count.
//!
//! Re-submitting some tasks of an array of `N` (`sbatch --array=2,5 …` after those two
//! failed) gives them an array of their own; `--shard slurm/N` ([`slurm_shard_of`] with
//! `Some(N)`) then takes the task's ID as the shard of `N`, for arrays numbered `0-(N−1)`.
//!
//! ```
//! use hitch_campaign::slurm::{SlurmShard, slurm_shard};
//! let env = |k: &str| match k {
//!     "SLURM_ARRAY_TASK_ID" => Some("5".to_string()),
//!     "SLURM_ARRAY_TASK_MIN" => Some("1".to_string()),
//!     "SLURM_ARRAY_TASK_MAX" => Some("8".to_string()),
//!     "SLURM_ARRAY_TASK_COUNT" => Some("8".to_string()),
//!     "SLURM_CPUS_PER_TASK" => Some("2".to_string()),
//!     _ => None,
//! };
//! assert_eq!(slurm_shard(env).unwrap(), SlurmShard { shard: 4, of: 8, cpus: Some(2) });
//! ```

/// A Slurm array task's shard and CPUs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SlurmShard {
    /// The shard, from 0.
    pub shard: u64,
    /// The shards (the array's tasks).
    pub of: u64,
    /// `SLURM_CPUS_PER_TASK`, when Slurm set it.
    pub cpus: Option<usize>,
}

/// The shard of the array task whose variables `get` reads (`std::env::var(..).ok()` in a
/// task); see the module docs.
pub fn slurm_shard(get: impl Fn(&str) -> Option<String>) -> Result<SlurmShard, String> {
    slurm_shard_of(get, None)
}

/// [`slurm_shard`], or with `shards = Some(N)` the task's ID as the shard of `N` (re-submitted
/// tasks of an array `0-(N−1)`; see the module docs).
pub fn slurm_shard_of(
    get: impl Fn(&str) -> Option<String>,
    shards: Option<u64>,
) -> Result<SlurmShard, String> {
    let num = |name: &str, required: bool| -> Result<Option<u64>, String> {
        match get(name) {
            None if required => Err(format!(
                "--shard slurm: {name} is not set: run it in a task of `sbatch --array=0-N` (or give --shard i/N)"
            )),
            None => Ok(None),
            Some(v) => v
                .trim()
                .parse::<u64>()
                .map(Some)
                .map_err(|_| format!("--shard slurm: {name} = {v:?} is not a whole number >= 0")),
        }
    };
    let id = num("SLURM_ARRAY_TASK_ID", true)?.expect("required");
    let cpus = match get("SLURM_CPUS_PER_TASK") {
        None => None,
        Some(v) => Some(v.trim().parse::<usize>().ok().filter(|c| *c > 0).ok_or_else(|| {
            format!("--shard slurm: SLURM_CPUS_PER_TASK = {v:?} is not a whole number >= 1")
        })?),
    };
    if let Some(n) = shards {
        if id >= n {
            return Err(format!(
                "--shard slurm/{n}: SLURM_ARRAY_TASK_ID = {id} is not a shard of {n} (an array 0-{})",
                n.saturating_sub(1)
            ));
        }
        return Ok(SlurmShard { shard: id, of: n, cpus });
    }
    let count = num("SLURM_ARRAY_TASK_COUNT", true)?.expect("required");
    let min = num("SLURM_ARRAY_TASK_MIN", false)?.unwrap_or(0);
    let step = num("SLURM_ARRAY_TASK_STEP", false)?.unwrap_or(1);
    let max = num("SLURM_ARRAY_TASK_MAX", false)?;
    if count == 0 {
        return Err("--shard slurm: SLURM_ARRAY_TASK_COUNT = 0: an array has at least one task".into());
    }
    if step == 0 {
        return Err("--shard slurm: SLURM_ARRAY_TASK_STEP = 0: the array's step is at least 1".into());
    }
    if id < min || !(id - min).is_multiple_of(step) {
        return Err(format!(
            "--shard slurm: SLURM_ARRAY_TASK_ID = {id} is not a task of the array from SLURM_ARRAY_TASK_MIN = {min} in steps of {step}"
        ));
    }
    let shard = (id - min) / step;
    if let Some(max) = max
        && (max < min || (max - min) / step + 1 != count)
    {
        return Err(format!(
            "--shard slurm: the array {min}-{max}:{step} does not have SLURM_ARRAY_TASK_COUNT = {count} tasks: \
             only a range (`--array=0-{}`) names its shards; for a list of tasks give --shard i/N",
            count - 1
        ));
    }
    if shard >= count {
        return Err(format!(
            "--shard slurm: task {id} would be shard {shard}, beyond the SLURM_ARRAY_TASK_COUNT = {count} shards"
        ));
    }
    Ok(SlurmShard { shard, of: count, cpus })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| vars.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
    }

    #[test]
    fn array_variables_name_the_shard() {
        // `--array=0-15`: task 7 of 16.
        let v = [
            ("SLURM_ARRAY_TASK_ID", "7"),
            ("SLURM_ARRAY_TASK_COUNT", "16"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "15"),
        ];
        assert_eq!(slurm_shard(env(&v)).unwrap(), SlurmShard { shard: 7, of: 16, cpus: None });
        // `--array=10-40:10`: task 30 is shard 2 of 4, with 8 CPUs.
        let v = [
            ("SLURM_ARRAY_TASK_ID", "30"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "10"),
            ("SLURM_ARRAY_TASK_MAX", "40"),
            ("SLURM_ARRAY_TASK_STEP", "10"),
            ("SLURM_CPUS_PER_TASK", "8"),
        ];
        assert_eq!(slurm_shard(env(&v)).unwrap(), SlurmShard { shard: 2, of: 4, cpus: Some(8) });
        // Without MIN/MAX (older Slurm): from 0.
        let v = [("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_COUNT", "4")];
        assert_eq!(slurm_shard(env(&v)).unwrap().shard, 3);
    }

    #[test]
    fn missing_or_inconsistent_variables_are_refused_by_name() {
        let says = |v: &[(&str, &str)], what: &[&str]| {
            let e = slurm_shard(env(v)).unwrap_err();
            for w in what {
                assert!(e.contains(w), "`{e}` does not say `{w}`");
            }
        };
        says(&[("SLURM_ARRAY_TASK_COUNT", "4")], &["SLURM_ARRAY_TASK_ID is not set", "--shard i/N"]);
        says(&[("SLURM_ARRAY_TASK_ID", "1")], &["SLURM_ARRAY_TASK_COUNT is not set"]);
        says(
            &[("SLURM_ARRAY_TASK_ID", "x"), ("SLURM_ARRAY_TASK_COUNT", "4")],
            &["SLURM_ARRAY_TASK_ID = \"x\""],
        );
        says(&[("SLURM_ARRAY_TASK_ID", "0"), ("SLURM_ARRAY_TASK_COUNT", "0")], &["COUNT = 0"]);
        // A list of tasks, `--array=1,4,9`: MIN 1, MAX 9, COUNT 3.
        says(
            &[
                ("SLURM_ARRAY_TASK_ID", "4"),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_MAX", "9"),
            ],
            &["does not have SLURM_ARRAY_TASK_COUNT = 3 tasks", "--array=0-2"],
        );
        says(
            &[
                ("SLURM_ARRAY_TASK_ID", "5"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_STEP", "2"),
            ],
            &["SLURM_ARRAY_TASK_ID = 5 is not a task"],
        );
        says(
            &[("SLURM_ARRAY_TASK_ID", "4"), ("SLURM_ARRAY_TASK_COUNT", "4")],
            &["beyond the SLURM_ARRAY_TASK_COUNT = 4"],
        );
        says(
            &[("SLURM_ARRAY_TASK_ID", "0"), ("SLURM_ARRAY_TASK_COUNT", "4"), ("SLURM_CPUS_PER_TASK", "0")],
            &["SLURM_CPUS_PER_TASK = \"0\""],
        );
    }

    #[test]
    fn a_resubmitted_task_names_its_shard_of_the_whole_array() {
        // `sbatch --array=2` after task 2 of `--array=0-3` failed: an array of one task, 2-2.
        let v = [
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "1"),
            ("SLURM_ARRAY_TASK_MIN", "2"),
            ("SLURM_ARRAY_TASK_MAX", "2"),
        ];
        assert_eq!(slurm_shard(env(&v)).unwrap().of, 1, "alone, it is an array of one");
        assert_eq!(slurm_shard_of(env(&v), Some(4)).unwrap(), SlurmShard { shard: 2, of: 4, cpus: None });
        let e = slurm_shard_of(env(&v), Some(2)).unwrap_err();
        assert!(e.contains("SLURM_ARRAY_TASK_ID = 2 is not a shard of 2"), "{e}");
    }
}
