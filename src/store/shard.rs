//! Which runs a process owns: shard `K/N` of a sweep, by run id (see [`crate::exec`] for the
//! assignment's rationale).

/// A shard that cannot be: what `K/N` must look like.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    #[error("'{0}' is not K/N (e.g. 3/8)")]
    NotKOfN(String),
    #[error("'{part}' in '{text}' is not a whole number")]
    NotANumber { part: String, text: String },
    #[error("shard {index}/{count}: needs 1 ≤ K ≤ N")]
    OutOfRange { index: u64, count: u64 },
    #[error("task {task} is below the array's first index {first}")]
    BelowArray { task: u64, first: u64 },
}

/// Which part of a sweep to run: shard `index` (1-based) of `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// `K/N`, as [`Shard::parse`] reads it.
    pub fn describe(&self) -> String {
        format!("{}/{}", self.index, self.count)
    }

    /// Parse `K/N` with 1 ≤ K ≤ N.
    pub fn parse(s: &str) -> Result<Shard, ShardError> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| ShardError::NotKOfN(s.to_string()))?;
        let number = |x: &str| {
            x.trim().parse::<u64>().map_err(|_| ShardError::NotANumber {
                part: x.to_string(),
                text: s.to_string(),
            })
        };
        Shard::new(number(k)?, number(n)?)
    }

    /// Shard `index` of `count`, checked.
    pub fn new(index: u64, count: u64) -> Result<Shard, ShardError> {
        if count == 0 || index == 0 || index > count {
            return Err(ShardError::OutOfRange { index, count });
        }
        Ok(Shard { index, count })
    }

    /// Runs of a `total`-run sweep in this shard.
    /// The shard of task `task` of a job array whose first index is `first` and which has
    /// `count` tasks (Slurm's `SLURM_ARRAY_TASK_ID`, `_MIN`, `_COUNT`): task `first` is shard 1.
    /// A contiguous array maps its tasks onto shards 1..=count one to one.
    pub fn of_array_task(task: u64, first: u64, count: u64) -> Result<Shard, ShardError> {
        if task < first {
            return Err(ShardError::BelowArray { task, first });
        }
        Shard::new(task - first + 1, count)
    }

    pub fn runs(&self, total: u64) -> u64 {
        let (n, k) = (self.count, self.index - 1);
        let (full, rem) = (total / n, total % n);
        // The partial last block gives this shard a run if its position there is < rem.
        let p_last = (k + n - full % n) % n;
        full + (p_last < rem) as u64
    }

    /// The j-th run id of this shard (ascending in j).
    pub fn run_id(&self, j: u64) -> u64 {
        let (n, k) = (self.count, self.index - 1);
        j * n + (k + n - j % n) % n
    }

    /// The shard (1-based index) of `count` that owns `run_id`.
    pub fn owner(run_id: u64, count: u64) -> u64 {
        (run_id % count + run_id / count) % count + 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_run_ids() {
        for total in [0u64, 1, 7, 100] {
            for n in 1..5 {
                let mut all: Vec<u64> = (1..=n)
                    .flat_map(|k| {
                        let s = Shard::new(k, n).unwrap();
                        (0..s.runs(total)).map(move |j| s.run_id(j))
                    })
                    .collect();
                all.sort();
                assert_eq!(
                    all,
                    (0..total).collect::<Vec<_>>(),
                    "total {total}, {n} shards"
                );
            }
        }
    }

    /// With two controllers (ids alternate) and two shards, each shard gets both controllers.
    #[test]
    fn shards_balance_controllers() {
        for k in 1..=2 {
            let s = Shard::new(k, 2).unwrap();
            let even = (0..s.runs(100))
                .filter(|&j| s.run_id(j).is_multiple_of(2))
                .count();
            assert_eq!(even, 25);
        }
    }

    #[test]
    fn shard_parsing() {
        assert_eq!(Shard::parse("3/8").unwrap(), Shard { index: 3, count: 8 });
        assert!(Shard::parse("0/8").is_err());
        assert!(Shard::parse("9/8").is_err());
        assert!(Shard::parse("3").is_err());
    }

    /// A job array's tasks map onto shards 1..=count from its first index, whatever that is;
    /// a task before it, or past the count, is refused.
    #[test]
    fn array_tasks_are_shards_from_the_first_index() {
        assert_eq!(
            Shard::of_array_task(10, 10, 4).unwrap(),
            Shard { index: 1, count: 4 }
        );
        assert_eq!(
            Shard::of_array_task(13, 10, 4).unwrap(),
            Shard { index: 4, count: 4 }
        );
        assert_eq!(
            Shard::of_array_task(9, 10, 4),
            Err(ShardError::BelowArray { task: 9, first: 10 })
        );
        assert!(matches!(
            Shard::of_array_task(14, 10, 4),
            Err(ShardError::OutOfRange { index: 5, count: 4 })
        ));
    }
}
