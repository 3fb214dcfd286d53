//! Which entries of a manifest one process runs: `--shard INDEX/COUNT`, or the index variables
//! of the engine that started it (Kubernetes Indexed Jobs, Slurm job arrays, a CI matrix).
//! Entry `i` (manifest order) belongs to shard `i mod COUNT`.

use std::fmt;

/// `WORKCELL_SHARD=INDEX/COUNT`: a CI matrix's shard (GitHub Actions, GitLab `parallel`).
pub const SHARD_ENV: &str = "WORKCELL_SHARD";
/// Shard count for `JOB_COMPLETION_INDEX` (an Indexed Job's `completions`).
pub const SHARD_COUNT_ENV: &str = "WORKCELL_SHARD_COUNT";
/// Kubernetes Indexed Jobs: the pod's 0-based completion index.
pub const K8S_INDEX_ENV: &str = "JOB_COMPLETION_INDEX";
/// Slurm job arrays: this task's id, the number of tasks, the lowest id and the id step.
pub const SLURM_ENVS: [&str; 4] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_STEP",
];

/// Most shards: more shards than [`super::MAX_ENTRIES`] would leave shards empty.
pub const MAX_SHARDS: usize = super::MAX_ENTRIES;

/// One share of a manifest: entries `i` with `i mod count == index`.
///
/// Round-robin rather than a hash of the name: every shard gets `n / count` entries to within
/// one for any `count` (a hash is lumpy at small counts), similar entries written next to each
/// other (all servo replays) spread over the shards, and appending entries at the end of the
/// manifest never moves an existing entry to another shard.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 0-based shard index, below `count`.
    pub index: usize,
    /// Number of shards, at least 1.
    pub count: usize,
}

impl Shard {
    /// The whole manifest: one shard.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Whether manifest entry `entry` belongs to this shard.
    pub fn owns(self, entry: usize) -> bool {
        entry % self.count == self.index
    }

    /// `INDEX/COUNT` with `INDEX < COUNT <= MAX_SHARDS`; the error says what is allowed.
    pub fn parse(s: &str) -> Result<Shard, String> {
        let allowed =
            format!("expected INDEX/COUNT with 0 <= INDEX < COUNT <= {MAX_SHARDS}, e.g. 0/4");
        let Some((i, c)) = s.split_once('/') else {
            return Err(format!("`{s}`: {allowed}"));
        };
        match (i.trim().parse::<usize>(), c.trim().parse::<usize>()) {
            (Ok(index), Ok(count)) if index < count && count <= MAX_SHARDS => {
                Ok(Shard { index, count })
            }
            _ => Err(format!("`{s}`: {allowed}")),
        }
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// A shard variable in the environment with a value we cannot use.
#[derive(Debug, thiserror::Error)]
pub enum ShardError {
    /// A variable is not what its engine defines.
    #[error("environment variable {variable} = `{value}`: {allowed}")]
    BadVariable {
        /// The variable.
        variable: String,
        /// Its value.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// An index without a count.
    #[error(
        "environment variable {variable} = `{value}` gives the shard index but not the count: set {SHARD_COUNT_ENV} (or --shard-count) to the number of shards (the Job's completions)"
    )]
    MissingCount {
        /// The index variable.
        variable: String,
        /// Its value.
        value: String,
    },
    /// `--shard-count` without `JOB_COMPLETION_INDEX`.
    #[error(
        "--shard-count {count} is the count for {K8S_INDEX_ENV}, which is not set; use --shard INDEX/COUNT"
    )]
    CountWithoutIndex {
        /// The count given.
        count: usize,
    },
}

/// Where the shard came from, for the stderr line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ShardChoice {
    /// The shard.
    pub shard: Shard,
    /// `--shard`, the variables used, or `no --shard and no shard variable`.
    pub source: String,
}

fn number(variable: &str, value: &str) -> Result<usize, ShardError> {
    value
        .trim()
        .parse::<usize>()
        .map_err(|_| ShardError::BadVariable {
            variable: variable.to_string(),
            value: value.to_string(),
            allowed: "expected a whole number >= 0".to_string(),
        })
}

/// The shard of this process: `flag` (`--shard`) first, then [`SHARD_ENV`], then
/// [`K8S_INDEX_ENV`] with `count_flag` or [`SHARD_COUNT_ENV`], then the Slurm array
/// variables (index `(ID − MIN) / STEP` of `COUNT`), else the whole manifest. `env` looks a
/// variable up (`std::env::var(..).ok()` in the binary, a table in tests).
pub fn resolve(
    flag: Option<Shard>,
    count_flag: Option<usize>,
    env: impl Fn(&str) -> Option<String>,
) -> Result<ShardChoice, ShardError> {
    let choice = |shard, source: String| Ok(ShardChoice { shard, source });
    if let Some(shard) = flag {
        return choice(shard, "--shard".to_string());
    }
    if let Some(value) = env(SHARD_ENV) {
        let shard = Shard::parse(&value).map_err(|allowed| ShardError::BadVariable {
            variable: SHARD_ENV.to_string(),
            value: value.clone(),
            allowed: allowed
                .split_once(": ")
                .map_or(allowed.clone(), |(_, a)| a.to_string()),
        })?;
        return choice(shard, format!("{SHARD_ENV}={value}"));
    }
    if let Some(value) = env(K8S_INDEX_ENV) {
        let index = number(K8S_INDEX_ENV, &value)?;
        let (count, count_source) = match (count_flag, env(SHARD_COUNT_ENV)) {
            (Some(c), _) => (c, format!("--shard-count {c}")),
            (None, Some(c)) => (
                number(SHARD_COUNT_ENV, &c)?,
                format!("{SHARD_COUNT_ENV}={c}"),
            ),
            (None, None) => {
                return Err(ShardError::MissingCount {
                    variable: K8S_INDEX_ENV.to_string(),
                    value,
                });
            }
        };
        let shard = checked(K8S_INDEX_ENV, &value, index, count)?;
        return choice(shard, format!("{K8S_INDEX_ENV}={value} and {count_source}"));
    }
    if let Some(count) = count_flag {
        return Err(ShardError::CountWithoutIndex { count });
    }
    if let Some(id_value) = env(SLURM_ENVS[0]) {
        return slurm(&id_value, &env);
    }
    choice(
        Shard::ALL,
        "no --shard and no shard variable: the whole manifest".to_string(),
    )
}

/// `index < count <= MAX_SHARDS`, else the index variable is named.
fn checked(variable: &str, value: &str, index: usize, count: usize) -> Result<Shard, ShardError> {
    if count == 0 || count > MAX_SHARDS || index >= count {
        return Err(ShardError::BadVariable {
            variable: variable.to_string(),
            value: value.to_string(),
            allowed: format!(
                "expected a shard index below the shard count {count} (and 1 <= count <= {MAX_SHARDS})"
            ),
        });
    }
    Ok(Shard { index, count })
}

/// A Slurm array task: `--array=MIN-MAX:STEP` runs `COUNT` tasks with ids `MIN + k·STEP`.
fn slurm(id_value: &str, env: &impl Fn(&str) -> Option<String>) -> Result<ShardChoice, ShardError> {
    let [id_var, count_var, min_var, step_var] = SLURM_ENVS;
    let id = number(id_var, id_value)?;
    let Some(count_value) = env(count_var) else {
        return Err(ShardError::MissingCount {
            variable: id_var.to_string(),
            value: id_value.to_string(),
        });
    };
    let count = number(count_var, &count_value)?;
    let min = env(min_var).map_or(Ok(0), |v| number(min_var, &v))?;
    let step = env(step_var)
        .map_or(Ok(1), |v| number(step_var, &v))?
        .max(1);
    if id < min || (id - min) % step != 0 {
        return Err(ShardError::BadVariable {
            variable: id_var.to_string(),
            value: id_value.to_string(),
            allowed: format!(
                "expected a task id MIN + k*STEP with {min_var}={min}, {step_var}={step}"
            ),
        });
    }
    let shard = checked(id_var, id_value, (id - min) / step, count)?;
    Ok(ShardChoice {
        shard,
        source: format!(
            "{id_var}={id_value}, {count_var}={count_value}, {min_var}={min}, {step_var}={step}"
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let pairs: Vec<(String, String)> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |name| {
            pairs
                .iter()
                .find(|(k, _)| k == name)
                .map(|(_, v)| v.clone())
        }
    }

    #[test]
    fn every_entry_is_in_exactly_one_shard_for_every_count() {
        // Counted independently of `owns`' formula: each entry's shards are listed by scanning.
        for count in 1..=7 {
            let mut sizes = vec![0usize; count];
            for entry in 0..23 {
                let owners: Vec<usize> = (0..count)
                    .filter(|&index| Shard { index, count }.owns(entry))
                    .collect();
                assert_eq!(
                    owners.len(),
                    1,
                    "entry {entry} of {count} shards: {owners:?}"
                );
                sizes[owners[0]] += 1;
            }
            let (lo, hi) = (sizes.iter().min(), sizes.iter().max());
            assert!(hi.zip(lo).is_some_and(|(h, l)| h - l <= 1), "{sizes:?}");
        }
    }

    #[test]
    fn shard_text_is_index_below_count() {
        assert_eq!(Shard::parse("2/4"), Ok(Shard { index: 2, count: 4 }));
        for bad in ["4/4", "1", "-1/4", "0/0", "a/b", "1/100001"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_flag_wins_then_workcell_shard_then_kubernetes_then_slurm() {
        let all = env(&[
            ("WORKCELL_SHARD", "1/3"),
            ("JOB_COMPLETION_INDEX", "2"),
            ("WORKCELL_SHARD_COUNT", "4"),
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
        ]);
        let flag = Shard { index: 0, count: 2 };
        assert_eq!(resolve(Some(flag), None, &all).unwrap().shard, flag);
        let c = resolve(None, None, &all).unwrap();
        assert_eq!(
            (c.shard, c.source.as_str()),
            (Shard { index: 1, count: 3 }, "WORKCELL_SHARD=1/3")
        );
        let k8s = env(&[("JOB_COMPLETION_INDEX", "2"), ("WORKCELL_SHARD_COUNT", "4")]);
        let c = resolve(None, None, &k8s).unwrap();
        assert_eq!(c.shard, Shard { index: 2, count: 4 });
        assert_eq!(
            c.source,
            "JOB_COMPLETION_INDEX=2 and WORKCELL_SHARD_COUNT=4"
        );
        let c = resolve(None, Some(5), &k8s).unwrap();
        assert_eq!(c.shard, Shard { index: 2, count: 5 });
        // --array=3-11:4 runs tasks 3, 7, 11: task 7 is shard 1 of 3.
        let slurm = env(&[
            ("SLURM_ARRAY_TASK_ID", "7"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
            ("SLURM_ARRAY_TASK_MIN", "3"),
            ("SLURM_ARRAY_TASK_STEP", "4"),
        ]);
        assert_eq!(
            resolve(None, None, &slurm).unwrap().shard,
            Shard { index: 1, count: 3 }
        );
        assert_eq!(resolve(None, None, env(&[])).unwrap().shard, Shard::ALL);
    }

    #[test]
    fn bad_variables_are_named() {
        let m = |pairs: &[(&str, &str)], count: Option<usize>| {
            resolve(None, count, env(pairs)).unwrap_err().to_string()
        };
        assert_eq!(
            m(&[("WORKCELL_SHARD", "4/4")], None),
            "environment variable WORKCELL_SHARD = `4/4`: expected INDEX/COUNT with 0 <= INDEX < COUNT <= 100000, e.g. 0/4"
        );
        assert!(m(&[("JOB_COMPLETION_INDEX", "1")], None).contains("set WORKCELL_SHARD_COUNT"));
        assert!(
            m(
                &[("JOB_COMPLETION_INDEX", "x"), ("WORKCELL_SHARD_COUNT", "4")],
                None
            )
            .starts_with("environment variable JOB_COMPLETION_INDEX = `x`")
        );
        assert!(
            m(
                &[("JOB_COMPLETION_INDEX", "4"), ("WORKCELL_SHARD_COUNT", "4")],
                None
            )
            .contains("below the shard count 4")
        );
        assert!(m(&[], Some(4)).starts_with("--shard-count 4"));
        assert!(
            m(&[("SLURM_ARRAY_TASK_ID", "2")], None).starts_with(
                "environment variable SLURM_ARRAY_TASK_ID = `2` gives the shard index"
            )
        );
        assert!(
            m(
                &[
                    ("SLURM_ARRAY_TASK_ID", "4"),
                    ("SLURM_ARRAY_TASK_COUNT", "3"),
                    ("SLURM_ARRAY_TASK_MIN", "3"),
                    ("SLURM_ARRAY_TASK_STEP", "4"),
                ],
                None
            )
            .contains("MIN + k*STEP")
        );
    }
}
