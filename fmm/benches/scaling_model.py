#!/usr/bin/env python3
"""Model of the time per apply of the distributed spectral Ewald Stokeslet sum (DistEwaldPlan) at
tolerance 1e-6, for suspensions of 1e3 to 1e5 red blood cells of 642 vertices on 1 to 1024 cores of a
cluster. Printed as markdown tables for fmm/SCALING.md. Every constant is named and explained there.

Run: python3 fmm/benches/scaling_model.py
"""
import math

# ---- compute rates (core-seconds), from the single-node N = 1e6, tol 1e-6, 1-thread row of
# fmm/README.md (quiet machine; grid 324^3, P = 9, r_c = 0.0313 in the unit cube) ----
N_REF = 1e6
M_REF = 324
P_W = 9  # window support
T_REAL = 10.83  # s, real-space sum
T_SPREAD = 2.11  # s, spreading 3 components
T_GATHER = 1.54  # s, gathering 3 components
T_WEIGHTS = 0.92  # s, window weights of the points
T_FFT = 2.98  # s, 6 transforms of 324^3
R_C = 0.0313
PAIRS_PER_POINT = N_REF * 4.0 / 3.0 * math.pi * R_C**3  # uniform points: ~128
C_PAIR = T_REAL / (N_REF * PAIRS_PER_POINT)
C_SPREAD = T_SPREAD / (N_REF * 3 * P_W**3)
C_GATHER = T_GATHER / (N_REF * 3 * P_W**3)
C_WEIGHT = T_WEIGHTS / N_REF
C_FFT = T_FFT / (6 * M_REF**3 * math.log2(M_REF**3))  # per grid point per transform per log2 factor
GRID_PER_POINT = M_REF**3 / N_REF  # grid points per source at fixed tolerance and density

# ---- cluster ----
BW_NODE = 12.5e9  # bytes/s injection bandwidth per node (100 Gb/s InfiniBand)
LATENCY = 1.5e-6  # s per message
CORES_PER_NODE = 64

VERTS = 642


def apply_time(n_rbc, cores, threads):
    """Seconds per Stokeslet apply, and its parts."""
    n = VERTS * n_rbc
    m = round((GRID_PER_POINT * n) ** (1 / 3))
    ranks = max(1, cores // threads)
    p_eff = min(ranks, m)  # slab limit: ranks beyond M1 own no plane and no point
    workers = p_eff * threads
    comp = (
        C_PAIR * n * PAIRS_PER_POINT
        + (C_SPREAD + C_GATHER) * n * 3 * P_W**3
        + C_WEIGHT * n
        + C_FFT * 6 * m**3 * math.log2(m**3)
    ) / workers
    if ranks == 1:
        return comp, 0.0, m, p_eff
    ranks_per_node = max(1, min(ranks, CORES_PER_NODE // threads))
    bw_rank = BW_NODE / ranks_per_node
    complex_pts = m * m * (m // 2 + 1)
    fft_bytes = 6 * 16 * complex_pts * (1 - 1 / p_eff) / p_eff
    fft_t = fft_bytes / bw_rank + 6 * (p_eff - 1) * LATENCY
    ghost_planes = P_W + 2
    halo_bytes = 2 * 3 * ghost_planes * m * m * 8
    halo_t = halo_bytes / bw_rank + 4 * LATENCY
    slab = 1.0 / p_eff  # slab width in units of L1
    ghost_frac = min(1.0, 2 * R_C * (N_REF / n) ** (1 / 3) / slab)
    ghosts_bytes = n / p_eff * ghost_frac * 48
    mig_bytes = n / p_eff * (1 - 1 / p_eff) * (48 + 24)
    pts_t = (ghosts_bytes + mig_bytes) / bw_rank + 6 * (p_eff - 1) * LATENCY
    # agree, flags, counts: a few all-gathers of P words
    coll_t = 8 * (math.log2(p_eff) * LATENCY + 8 * p_eff / bw_rank)
    comm = fft_t + halo_t + pts_t + coll_t
    return comp + comm, comm, m, p_eff


def table(threads):
    cores_list = [1, 4, 16, 64, 256, 1024]
    print(f"\n{threads} thread(s) per rank, {CORES_PER_NODE} cores per node\n")
    print("| RBCs | N | grid | " + " | ".join(f"{c} cores" for c in cores_list) + " |")
    print("|---|---|---|" + "---|" * len(cores_list))
    for n_rbc in [1e3, 1e4, 1e5]:
        cells = []
        m = None
        for c in cores_list:
            if c < threads:
                cells.append("-")
                continue
            t, comm, m, p_eff = apply_time(n_rbc, c, threads)
            ranks = c // threads
            flag = "" if p_eff == ranks else f", slab-limited to {p_eff} ranks"
            cells.append(f"{t:.3g} s ({100 * comm / t:.0f}% comm{flag})")
        n = int(VERTS * n_rbc)
        print(f"| {n_rbc:.0e} | {n:.2e} | {m}^3 | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    print(f"C_PAIR {C_PAIR:.3e} s, C_SPREAD {C_SPREAD:.3e} s, C_GATHER {C_GATHER:.3e} s, "
          f"C_WEIGHT {C_WEIGHT:.3e} s, C_FFT {C_FFT:.3e} s (per point per log2), "
          f"pairs/point {PAIRS_PER_POINT:.1f}, grid/point {GRID_PER_POINT:.1f}")
    table(1)
    table(8)
