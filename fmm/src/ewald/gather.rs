//! Gathering (interpolating) a grid component at points with the ES window: the adjoint of spreading.
//! The periodic main region is first copied into the padding ([`unfold`]), so that every window reads
//! contiguous rows.

use rayon::prelude::{IndexedParallelIterator, ParallelIterator, ParallelSliceMut};

use super::spread::{GridGeometry, PointWeights};

/// Copies the periodic main region `[off, off + m)^3` of the grid into its padding.
pub fn unfold(g: &GridGeometry, grid: &mut [f64]) {
    let plane = g.plane();
    let (m, mp, off) = (g.m, g.mp, g.off);
    let m3p = mp[2];
    {
        let main = &mut grid[off * plane..(off + m[0]) * plane];
        main.par_chunks_mut(plane).for_each(|pl| {
            for j in off..off + m[1] {
                let row = &mut pl[j * m3p..(j + 1) * m3p];
                for kp in (0..m3p).filter(|&kp| kp < off || kp >= off + m[2]) {
                    let src = if kp < off { kp + m[2] } else { kp - m[2] };
                    row[kp] = row[src];
                }
            }
            for jp in (0..mp[1]).filter(|&jp| jp < off || jp >= off + m[1]) {
                let src = if jp < off { jp + m[1] } else { jp - m[1] };
                pl.copy_within(src * m3p..(src + 1) * m3p, jp * m3p);
            }
        });
    }
    for ip in (0..mp[0]).filter(|&ip| ip < off || ip >= off + m[0]) {
        let src = if ip < off { ip + m[0] } else { ip - m[0] };
        grid.copy_within(src * plane..(src + 1) * plane, ip * plane);
    }
}

/// Interpolates the (unfolded) grid at the sorted points: `out[i] = sum_window grid * weights`, in the
/// sorted order of `pw`.
pub fn gather(g: &GridGeometry, pw: &PointWeights, grid: &[f64], out: &mut [f64]) {
    macro_rules! dispatch {
        ($($p:literal),*) => {
            match g.p {
                $($p => gather_p::<$p>(g, pw, grid, out),)*
                _ => unreachable!("support checked at plan time"),
            }
        };
    }
    dispatch!(3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16);
}

fn gather_p<const P: usize>(g: &GridGeometry, pw: &PointWeights, grid: &[f64], out: &mut [f64]) {
    let plane = g.plane();
    let m3p = g.mp[2];
    out.par_chunks_mut(512).enumerate().for_each(|(c, ch)| {
        for (k, o) in ch.iter_mut().enumerate() {
            let i = c * 512 + k;
            let b = pw.base[i];
            let ws = &pw.w[i * 3 * P..(i + 1) * 3 * P];
            let wx: &[f64; P] = ws[..P].try_into().unwrap();
            let wy: &[f64; P] = ws[P..2 * P].try_into().unwrap();
            let wz: &[f64; P] = ws[2 * P..].try_into().unwrap();
            let start = b[0] as usize * plane + b[1] as usize * m3p + b[2] as usize;
            let mut acc = 0.0;
            for a in 0..P {
                let pa = start + a * plane;
                let mut sa = 0.0;
                for bb in 0..P {
                    let o = pa + bb * m3p;
                    let row: &[f64; P] = grid[o..o + P].try_into().unwrap();
                    let mut s = 0.0;
                    for kk in 0..P {
                        s += row[kk] * wz[kk];
                    }
                    sa += s * wy[bb];
                }
                acc += sa * wx[a];
            }
            *o = acc;
        }
    });
}
