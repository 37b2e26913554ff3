//! Which rank owns which objects: contiguous blocks of the solver's object numbering, balanced by vertex
//! count (module docs of [`super`]).

use std::ops::Range;

/// Contiguous blocks of objects per rank, balanced by vertex count, and the vertex ranges they own.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Ownership {
    /// `first_object[r]..first_object[r + 1]`: the objects of rank `r`.
    first_object: Vec<usize>,
    /// Start of each object's vertices in the global numbering, and the total at the end.
    vertex_start: Vec<usize>,
}

impl Ownership {
    /// Blocks for `size` ranks over objects with `vertex_counts[k]` vertices: rank `r`'s block ends at the
    /// first object whose cumulative vertex count reaches `(r + 1) T/size` (`T` the total), rounded to the
    /// nearer object boundary, so that each block holds `T/size` vertices to within one object. Ranks may
    /// get no object when there are fewer objects than ranks.
    pub fn balanced(vertex_counts: &[usize], size: usize) -> Self {
        let size = size.max(1);
        let mut vertex_start = Vec::with_capacity(vertex_counts.len() + 1);
        let mut acc = 0;
        vertex_start.push(0);
        for &c in vertex_counts {
            acc += c;
            vertex_start.push(acc);
        }
        let total = acc as f64;
        let n = vertex_counts.len();
        let mut first_object = vec![0; size + 1];
        let mut k = 0;
        for (r, first) in first_object.iter_mut().enumerate().take(size).skip(1) {
            let goal = total * r as f64 / size as f64;
            // Advance while taking the next object brings the cumulative count nearer to the goal.
            while k < n {
                let here = vertex_start[k] as f64;
                let next = vertex_start[k + 1] as f64;
                if (next - goal).abs() <= (here - goal).abs() {
                    k += 1;
                } else {
                    break;
                }
            }
            *first = k;
        }
        first_object[size] = n;
        Self {
            first_object,
            vertex_start,
        }
    }

    /// Number of ranks.
    pub fn size(&self) -> usize {
        self.first_object.len() - 1
    }

    /// The objects owned by rank `r`.
    pub fn objects(&self, r: usize) -> Range<usize> {
        self.first_object[r]..self.first_object[r + 1]
    }

    /// The rank that owns object `k`.
    pub fn owner(&self, k: usize) -> usize {
        // The last rank whose block starts at or before k and is not empty at k.
        (0..self.size())
            .find(|&r| self.objects(r).contains(&k))
            .unwrap_or(self.size() - 1)
    }

    /// The vertices (global numbering) owned by rank `r`: contiguous, since its objects are.
    pub fn vertices(&self, r: usize) -> Range<usize> {
        let o = self.objects(r);
        self.vertex_start[o.start]..self.vertex_start[o.end]
    }

    /// Total number of vertices.
    pub fn n_vertices(&self) -> usize {
        *self.vertex_start.last().unwrap_or(&0)
    }

    /// Total number of objects.
    pub fn n_objects(&self) -> usize {
        self.vertex_start.len() - 1
    }

    /// The vertices of object `k` (global numbering).
    pub fn object_vertices(&self, k: usize) -> Range<usize> {
        self.vertex_start[k]..self.vertex_start[k + 1]
    }
}

#[cfg(test)]
mod tests {
    use super::Ownership;

    #[test]
    fn blocks_are_contiguous_complete_and_balanced() {
        // Ten cells of 642 vertices and one wall of 1500: on 2 ranks the halves are 3960 vertices; the
        // nearest object boundary is after object 6 (3852) against after 7 (4494).
        let mut counts = vec![642; 10];
        counts.push(1500);
        let o = Ownership::balanced(&counts, 2);
        assert_eq!(o.objects(0), 0..6);
        assert_eq!(o.objects(1), 6..11);
        assert_eq!(o.vertices(1).end, 7920);
        for size in 1..=13 {
            let o = Ownership::balanced(&counts, size);
            let mut next = 0;
            for r in 0..size {
                assert_eq!(o.objects(r).start, next);
                next = o.objects(r).end;
                for k in o.objects(r) {
                    assert_eq!(o.owner(k), r);
                }
            }
            assert_eq!(next, 11);
            // Balanced to within one object (the largest has 1500 vertices).
            if size <= 11 {
                for r in 0..size {
                    let got = o.vertices(r).len() as f64;
                    assert!(
                        (got - 7920.0 / size as f64).abs() <= 1500.0,
                        "{size}: {got}"
                    );
                }
            }
        }
    }
}
