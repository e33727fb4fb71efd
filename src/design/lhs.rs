//! Latin hypercube strata without storing a permutation: stratum j of an N-point design is
//! π(j), where π is a keyed pseudo-random permutation of {0, …, N−1} evaluated point by point
//! (a four-round Feistel network on the smallest even power of two ≥ N, with cycle walking:
//! Black and Rogaway 2002). So the design's point j is a pure function of (key, N, j), in
//! O(1) expected time and memory, whatever the order in which runs are made.

use crate::seeds::splitmix64;

/// π_key(j) for j < n: a bijection of {0, …, n−1}.
pub fn permute(j: u64, n: u64, key: u64) -> u64 {
    assert!(j < n, "index {j} outside the permutation of {n}");
    if n <= 1 {
        return 0;
    }
    // Half width h: 2^(2h) ≥ n.
    let bits = 64 - (n - 1).leading_zeros();
    let h = bits.div_ceil(2).max(1);
    let mask = (1u64 << h) - 1;
    let mut x = j;
    loop {
        let (mut l, mut r) = (x >> h, x & mask);
        for round in 0..4u64 {
            let f = splitmix64(key ^ splitmix64(r ^ (round << 56))) & mask;
            (l, r) = (r, l ^ f);
        }
        x = (l << h) | r;
        if x < n {
            return x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_is_a_bijection_for_every_size() {
        for n in [1u64, 2, 3, 5, 16, 17, 100, 1000, 4097] {
            let mut seen = vec![false; n as usize];
            for j in 0..n {
                let p = permute(j, n, 42) as usize;
                assert!(!seen[p], "n = {n}: {p} twice");
                seen[p] = true;
            }
        }
    }

    /// Different keys give different permutations, and a permutation is not the identity.
    #[test]
    fn keys_shuffle() {
        let a: Vec<u64> = (0..64).map(|j| permute(j, 64, 1)).collect();
        let b: Vec<u64> = (0..64).map(|j| permute(j, 64, 2)).collect();
        assert_ne!(a, b);
        assert!(
            a.iter()
                .enumerate()
                .filter(|(j, p)| *j as u64 == **p)
                .count()
                < 8
        );
    }
}
