#!/usr/bin/env python3
"""Times FMM3D's free-space Stokes FMM (stfmm3d, from `pip install fmm3dpy`) for the hemobim-fmm benchmark.

Usage: fmm3d_compare.py --kernel stokeslet|stresslet --n N --eps TOL [--seed S]
Uniform random points in the unit cube with random strengths (normals for the stresslet), potential at
the sources only (ifppreg=1), threads from OMP_NUM_THREADS. Prints `time <seconds>` of the stfmm3d call.
"""
import argparse
import sys
import time

import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--kernel", choices=["stokeslet", "stresslet"], required=True)
    ap.add_argument("--n", type=int, required=True)
    ap.add_argument("--eps", type=float, required=True)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    try:
        import fmm3dpy
    except ImportError:
        print("fmm3dpy is not installed: pip install fmm3dpy", file=sys.stderr)
        return 3
    rng = np.random.default_rng(a.seed)
    src = np.asfortranarray(rng.random((3, a.n)))
    f = np.asfortranarray(rng.uniform(-1.0, 1.0, (3, a.n)))
    kw = {"eps": a.eps, "sources": src, "ifppreg": 1}
    if a.kernel == "stokeslet":
        kw["stoklet"] = f
    else:
        nv = rng.uniform(-1.0, 1.0, (3, a.n))
        nv /= np.linalg.norm(nv, axis=0)
        kw["strslet"] = f
        kw["strsvec"] = np.asfortranarray(nv)
    t = time.perf_counter()
    fmm3dpy.stfmm3d(**kw)
    print(f"time {time.perf_counter() - t:.6f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
