#!/usr/bin/env python3
"""Times FMM3D's free-space Stokes FMM (stfmm3d, from `pip install fmm3dpy`) for the hemobim-fmm benchmark.

Usage: fmm3d_compare.py --kernel stokeslet|stresslet --n N --eps TOL [--seed S]
Uniform random points in the unit cube with random strengths (normals for the stresslet), potential at
the sources only (ifppreg=1), threads from OMP_NUM_THREADS. Prints `time <seconds>` of the stfmm3d call.

With the environment variable FMM3D_DRIVER set to the executable built from `fmm3d_st_time.f90` against
an FMM3D library compiled from source with OpenMP and FAST_KER=ON (fmm/README.md), that executable is timed instead of
the fmm3dpy wheel (which is built without OpenMP and AVX); its points come from gfortran's generator,
the same distribution.
"""
import argparse
import os
import subprocess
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
    driver = os.environ.get("FMM3D_DRIVER")
    if driver:
        kern = "1" if a.kernel == "stokeslet" else "2"
        r = subprocess.run([driver, str(a.n), repr(a.eps), kern], capture_output=True, text=True)
        line = next((l for l in r.stdout.splitlines() if l.startswith("time ")), None)
        if r.returncode != 0 or line is None or " ier 0 " not in line + " ":
            print(f"FMM3D driver failed: {r.stdout} {r.stderr}", file=sys.stderr)
            return 4
        print("time " + line.split()[1])
        return 0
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
