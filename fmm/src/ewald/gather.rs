//! Gathering (interpolating) a grid component at points with the ES window: the adjoint of spreading.
//! The periodic main region is first copied into the padding ([`unfold`]), so that every window reads
//! contiguous rows.

use rayon::prelude::{IndexedParallelIterator, ParallelIterator, ParallelSliceMut};

use super::spread::{GridGeometry, PointWeights, prefetch_row, wide_available};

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
    let wide = wide_available();
    out.par_chunks_mut(512).enumerate().for_each(|(c, ch)| {
        #[cfg(target_arch = "x86_64")]
        if wide {
            // SAFETY: `wide` is true only when the CPU has AVX-512F, AVX2 and FMA
            // (`wide_available`), the target features of `gather_chunk_wide`, whose body is safe code.
            unsafe { gather_chunk_wide::<P>(pw, grid, ch, c * 512, plane, m3p) };
            return;
        }
        let _ = wide;
        gather_chunk::<P>(pw, grid, ch, c * 512, plane, m3p);
    });
}

/// [`gather_chunk`] compiled for AVX-512.
///
/// # Safety
/// The CPU must support AVX-512F, AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn gather_chunk_wide<const P: usize>(
    pw: &PointWeights,
    grid: &[f64],
    ch: &mut [f64],
    first: usize,
    plane: usize,
    m3p: usize,
) {
    gather_chunk::<P>(pw, grid, ch, first, plane, m3p)
}

/// Gathers the sorted points `first..first + ch.len()` into `ch`: per x-plane of the window, the rows
/// weighted by `wy` are summed element by element along z (vectorisable), then weighted by `wx`, and
/// the `P` partial sums along z are added with the weights `wz` at the end.
#[inline(always)]
fn gather_chunk<const P: usize>(
    pw: &PointWeights,
    grid: &[f64],
    ch: &mut [f64],
    first: usize,
    plane: usize,
    m3p: usize,
) {
    for (k, o) in ch.iter_mut().enumerate() {
        let i = first + k;
        let b = pw.base[i];
        let ws = &pw.w[i * 3 * P..(i + 1) * 3 * P];
        let wx: &[f64; P] = ws[..P].try_into().unwrap();
        let wy: &[f64; P] = ws[P..2 * P].try_into().unwrap();
        let wz: &[f64; P] = ws[2 * P..].try_into().unwrap();
        let start = b[0] as usize * plane + b[1] as usize * m3p + b[2] as usize;
        let mut acc = [0.0; P];
        for a in 0..P {
            let pa = start + a * plane;
            // the next y-row's leading edge ([`super::spread::prefetch_lines`])
            prefetch_row(grid, pa + P * m3p, P);
            let mut sa = [0.0; P];
            for bb in 0..P {
                let o = pa + bb * m3p;
                let row: &[f64; P] = grid[o..o + P].try_into().unwrap();
                for kk in 0..P {
                    sa[kk] += row[kk] * wy[bb];
                }
            }
            for kk in 0..P {
                acc[kk] += sa[kk] * wx[a];
            }
        }
        let mut s = 0.0;
        for kk in 0..P {
            s += acc[kk] * wz[kk];
        }
        *o = s;
    }
}
