//! Which runs a process owns: shard `K/N` of a sweep, by run id (see [`crate::exec`] for the
//! assignment's rationale).

/// Which part of a sweep to run: shard `index` (1-based) of `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// Parse `K/N` with 1 ≤ K ≤ N.
    pub fn parse(s: &str) -> Result<Shard, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("'{s}' is not K/N (e.g. 3/8)"))?;
        let k: u64 = k
            .trim()
            .parse()
            .map_err(|_| format!("'{k}' in '{s}' is not a whole number"))?;
        let n: u64 = n
            .trim()
            .parse()
            .map_err(|_| format!("'{n}' in '{s}' is not a whole number"))?;
        Shard::new(k, n)
    }

    /// Shard `index` of `count`, checked.
    pub fn new(index: u64, count: u64) -> Result<Shard, String> {
        if count == 0 || index == 0 || index > count {
            return Err(format!("shard {index}/{count}: needs 1 ≤ K ≤ N"));
        }
        Ok(Shard { index, count })
    }

    /// Runs of a `total`-run sweep in this shard.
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
