//! Block partition of `n` grid planes over `parts` ranks, for slabs that need not be even.

use std::ops::Range;

/// The block partition of `n` planes over `parts` ranks: rank `r` owns the contiguous planes
/// `start(r)..start(r + 1)` with `start(r) = r q + min(r, n mod parts)` and `q = n / parts`, so the first
/// `n mod parts` ranks own one plane more. A rank owns no plane when `n < parts`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SlabPartition {
    n: usize,
    parts: usize,
}

impl SlabPartition {
    /// The partition of `n` planes over `parts >= 1` ranks (`parts = 0` is treated as 1).
    pub fn new(n: usize, parts: usize) -> Self {
        SlabPartition {
            n,
            parts: parts.max(1),
        }
    }

    /// The number of planes.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The number of ranks.
    pub fn parts(&self) -> usize {
        self.parts
    }

    /// The first plane of rank `r` (`start(parts) = n`).
    pub fn start(&self, r: usize) -> usize {
        let (q, rem) = (self.n / self.parts, self.n % self.parts);
        r * q + r.min(rem)
    }

    /// The planes of rank `r`.
    pub fn range(&self, r: usize) -> Range<usize> {
        self.start(r)..self.start(r + 1)
    }

    /// The number of planes of rank `r`.
    pub fn len(&self, r: usize) -> usize {
        self.start(r + 1) - self.start(r)
    }

    /// Whether rank `r` owns no plane.
    pub fn is_empty(&self, r: usize) -> bool {
        self.len(r) == 0
    }

    /// The rank that owns plane `i < n`.
    pub fn owner(&self, i: usize) -> usize {
        let (q, rem) = (self.n / self.parts, self.n % self.parts);
        let big = rem * (q + 1);
        if i < big {
            i / (q + 1)
        } else {
            rem + (i - big) / q
        }
    }
}

#[cfg(test)]
mod tests {
    use super::SlabPartition;

    #[test]
    fn partition_covers_every_plane_once_and_is_balanced() {
        for n in 0..40 {
            for parts in 1..9 {
                let p = SlabPartition::new(n, parts);
                assert_eq!(p.start(0), 0);
                assert_eq!(p.start(parts), n);
                let lens: Vec<usize> = (0..parts).map(|r| p.len(r)).collect();
                assert_eq!(lens.iter().sum::<usize>(), n);
                let (lo, hi) = (*lens.iter().min().unwrap(), *lens.iter().max().unwrap());
                assert!(hi - lo <= 1, "n {n}, parts {parts}: {lens:?}");
                for i in 0..n {
                    assert!(
                        p.range(p.owner(i)).contains(&i),
                        "n {n}, parts {parts}, plane {i}"
                    );
                }
            }
        }
        let p = SlabPartition::new(10, 4);
        assert_eq!(
            (0..4).map(|r| p.range(r)).collect::<Vec<_>>(),
            vec![0..3, 3..6, 6..8, 8..10]
        );
    }
}
