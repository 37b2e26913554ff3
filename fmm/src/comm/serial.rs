//! The communicator of a single process: rank 0 of 1. No MPI code; every collective is a local copy.

use rustfft::num_complex::Complex64;

use super::{Comm, CommError, RankFailure, Result, check_counts, check_root};

/// The one-rank communicator of a serial run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SerialComm;

impl SerialComm {
    /// The serial communicator.
    pub fn new() -> Self {
        SerialComm
    }
}

fn copy_blocks<T: Copy>(
    op: &'static str,
    send: &[T],
    sc: &[usize],
    recv: &mut [T],
    rc: &[usize],
) -> Result<()> {
    check_counts(op, "send_counts", sc, 1, send.len())?;
    check_counts(op, "recv_counts", rc, 1, recv.len())?;
    if sc[0] != rc[0] {
        return Err(CommError::CountMismatch {
            op,
            what: format!(
                "rank 0 sends {} entries to itself but expects {}",
                sc[0], rc[0]
            ),
        });
    }
    recv.copy_from_slice(send);
    Ok(())
}

impl Comm for SerialComm {
    fn rank(&self) -> usize {
        0
    }

    fn size(&self) -> usize {
        1
    }

    fn barrier(&self) {}

    fn all_reduce_sum(&self, _buf: &mut [f64]) {}

    fn all_reduce_max(&self, _buf: &mut [f64]) {}

    fn all_to_all_v_f64(
        &self,
        send: &[f64],
        sc: &[usize],
        recv: &mut [f64],
        rc: &[usize],
    ) -> Result<()> {
        copy_blocks("all_to_all_v_f64", send, sc, recv, rc)
    }

    fn all_to_all_v_c64(
        &self,
        send: &[Complex64],
        sc: &[usize],
        recv: &mut [Complex64],
        rc: &[usize],
    ) -> Result<()> {
        copy_blocks("all_to_all_v_c64", send, sc, recv, rc)
    }

    fn broadcast_f64(&self, root: usize, _buf: &mut [f64]) -> Result<()> {
        check_root("broadcast_f64", root, 1)
    }

    fn broadcast_bytes(&self, root: usize, _buf: &mut Vec<u8>) -> Result<()> {
        check_root("broadcast_bytes", root, 1)
    }

    fn gather_f64(&self, local: &[f64]) -> Result<Option<Vec<Vec<f64>>>> {
        Ok(Some(vec![local.to_vec()]))
    }

    fn agree(&self, local: std::result::Result<(), String>) -> Result<()> {
        local.map_err(|message| CommError::RanksFailed {
            failures: vec![RankFailure { rank: 0, message }],
            size: 1,
            this_rank: 0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::comm::{displacements, max_in_rank_order, sum_in_rank_order};

    #[test]
    fn serial_collectives_are_identities() {
        let c = SerialComm::new();
        assert_eq!((c.rank(), c.size()), (0, 1));
        c.barrier();
        // A sum over one rank is the rank's own value, bit for bit (including -0.0).
        let mut v = [1.5, -0.0, f64::MAX];
        c.all_reduce_sum(&mut v);
        assert_eq!(v.map(f64::to_bits), [1.5, -0.0, f64::MAX].map(f64::to_bits));
        c.all_reduce_max(&mut v);
        assert_eq!(v.map(f64::to_bits), [1.5, -0.0, f64::MAX].map(f64::to_bits));
        let mut b = [3.0, 4.0];
        c.broadcast_f64(0, &mut b).unwrap();
        assert_eq!(b, [3.0, 4.0]);
        let mut bytes = b"scene".to_vec();
        c.broadcast_bytes(0, &mut bytes).unwrap();
        assert_eq!(bytes, b"scene");
        assert_eq!(
            c.gather_f64(&[1.0, 2.0]).unwrap(),
            Some(vec![vec![1.0, 2.0]])
        );
    }

    #[test]
    fn serial_all_to_all_copies_and_checks_counts() {
        let c = SerialComm::new();
        let send = [Complex64::new(1.0, 2.0), Complex64::new(3.0, 4.0)];
        let mut recv = [Complex64::default(); 2];
        c.all_to_all_v_c64(&send, &[2], &mut recv, &[2]).unwrap();
        assert_eq!(recv, send);
        let mut r3 = [0.0; 3];
        let e = c
            .all_to_all_v_f64(&[1.0, 2.0], &[2], &mut r3, &[3])
            .unwrap_err();
        assert!(
            e.to_string()
                .contains("rank 0 sends 2 entries to itself but expects 3"),
            "{e}"
        );
        let e = c
            .all_to_all_v_f64(&[1.0, 2.0], &[1, 1], &mut r3, &[3])
            .unwrap_err();
        assert!(
            e.to_string()
                .contains("send_counts has 2 entries, the communicator has 1 ranks"),
            "{e}"
        );
        let e = c
            .all_to_all_v_f64(&[1.0, 2.0], &[1], &mut r3, &[3])
            .unwrap_err();
        assert!(
            e.to_string()
                .contains("send_counts sum to 1, but the buffer holds 2"),
            "{e}"
        );
        let e = c.broadcast_f64(1, &mut r3).unwrap_err();
        assert_eq!(
            e.to_string(),
            "collective `broadcast_f64`: root rank 1 is outside 0..1"
        );
    }

    #[test]
    fn serial_agree_reports_the_failure_once() {
        let c = SerialComm::new();
        assert_eq!(c.agree(Ok(())), Ok(()));
        let e = c.agree(Err("forces: NaN at vertex 7".into())).unwrap_err();
        assert_eq!(e.to_string(), "rank 0 of 1 failed: forces: NaN at vertex 7");
        assert!(e.is_reporter());
    }

    #[test]
    fn rank_order_reductions() {
        // Three "ranks" of two entries each, stored rank after rank.
        let all = [1.0, 1e16, 2.0, -1e16, 3.0, 1.0];
        let mut s = [0.0; 2];
        sum_in_rank_order(&all, &mut s);
        // ((1 + 2) + 3) = 6 exactly; ((1e16 - 1e16) + 1) = 1 exactly (another order would give 0 or 2).
        assert_eq!(s, [6.0, 1.0]);
        let mut m = [0.0; 2];
        max_in_rank_order(&[1.0, f64::NAN, 5.0, 2.0, -1.0, 9.0], &mut m);
        assert_eq!(m[0], 5.0);
        assert!(m[1].is_nan(), "a NaN on one rank propagates");
        assert_eq!(displacements(&[3, 0, 2]), vec![0, 3, 3]);
    }

    #[test]
    fn failures_are_described_once_per_distinct_message() {
        let f = |rank: usize, m: &str| RankFailure {
            rank,
            message: m.into(),
        };
        let e = |failures| CommError::RanksFailed {
            failures,
            size: 4,
            this_rank: 1,
        };
        let one = e(vec![f(2, "bad scene")]);
        assert_eq!(one.to_string(), "rank 2 of 4 failed: bad scene");
        assert!(!one.is_reporter(), "only rank 0 prints an agreed failure");
        let all = e((0..4).map(|r| f(r, "unknown flag")).collect());
        assert_eq!(all.to_string(), "all 4 ranks failed: unknown flag");
        let mixed = e(vec![f(0, "NaN"), f(1, "short"), f(3, "NaN")]);
        assert_eq!(
            mixed.to_string(),
            "3 of 4 ranks failed:\n  ranks 0, 3 of 4: NaN\n  rank 1 of 4: short"
        );
    }
}
