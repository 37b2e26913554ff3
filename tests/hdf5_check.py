#!/usr/bin/env python3
"""Checks a hemobim HDF5 frame file (feature `hdf5`) and its XDMF sidecar from outside Rust.

Usage: python3 tests/hdf5_check.py FRAMES.h5 [MIN_FRAMES]

With h5py: the root attributes (format "hemobim-frames", version 1), /time finite and strictly increasing,
every object's connectivity (n, 3) integers indexing its vertices, every frame group a listed frame with
finite float64 positions (n, 3) and point fields (n,) or (n, 3), every listed frame present. With the
standard library's XML parser: the sidecar parses, its temporal collection has one entry per frame with the
times of /time, and every DataItem names an existing dataset of the stated shape. If the `vtk` package is
importable, VTK's XDMF reader (the one behind ParaView's "XDMF Reader") opens the sidecar, and its point
coordinates of every object and frame equal h5py's bit for bit. Prints "N passed, M failed" and exits 1 on
any failure.
"""

import os
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np

checks = {"passed": 0, "failed": 0}


def check(ok, message):
    if ok:
        checks["passed"] += 1
    else:
        checks["failed"] += 1
        print("FAILED:", message)


def main():
    path = sys.argv[1]
    min_frames = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    xmf = os.path.splitext(path)[0] + ".xmf"
    positions = {}  # (object, frame) -> float64 array
    with h5py.File(path, "r") as f:
        fmt = f.attrs.get("format")
        if isinstance(fmt, bytes):
            fmt = fmt.decode()
        check(fmt == "hemobim-frames", f"format attribute {fmt!r}")
        check(int(f.attrs.get("format_version", -1)) == 1, "format_version 1")
        times = f["time"][()]
        n = len(times)
        check(n >= min_frames, f"{n} frames, at least {min_frames} expected")
        check(bool(np.all(np.isfinite(times))), "finite times")
        check(bool(np.all(np.diff(times) > 0)), "strictly increasing times")
        seen = set()
        for name, obj in f["objects"].items():
            conn = obj["connectivity"][()]
            for key, frame in obj["frames"].items():
                k = int(key)
                check(k < n, f"{name} frame {key} is listed in /time ({n} frames)")
                seen.add(k)
                pos = frame["positions"]
                check(pos.dtype == np.float64 and pos.ndim == 2 and pos.shape[1] == 3,
                      f"{name}/{key}/positions float64 (n, 3), got {pos.dtype} {pos.shape}")
                x = pos[()]
                positions[(name, k)] = x
                nv = x.shape[0]
                check(bool(np.all(np.isfinite(x))), f"{name}/{key}/positions finite")
                c = frame["connectivity"][()] if "connectivity" in frame else conn
                check(np.issubdtype(c.dtype, np.integer) and c.ndim == 2 and c.shape[1] == 3,
                      f"{name}/{key} connectivity integer (n, 3)")
                check(int(c.min()) >= 0 and int(c.max()) < nv,
                      f"{name}/{key} connectivity indexes its {nv} vertices")
                for field, ds in frame.items():
                    if field in ("positions", "connectivity"):
                        continue
                    check(ds.dtype == np.float64 and ds.shape in [(nv,), (nv, 3)],
                          f"{name}/{key}/{field} float64 (nv,) or (nv, 3), got {ds.dtype} {ds.shape}")
                    check(bool(np.all(np.isfinite(ds[()]))), f"{name}/{key}/{field} finite")
        check(seen == set(range(n)), f"every listed frame has a group (have {sorted(seen)})")

        tree = ET.parse(xmf)
        series = [g for g in tree.iter("Grid") if g.get("CollectionType") == "Temporal"]
        check(len(series) == 1, "one temporal collection")
        steps = [g for g in series[0] if g.tag == "Grid"]
        check(len(steps) == n, f"{len(steps)} sidecar frames for {n} in /time")
        xt = [float(g.find("Time").get("Value")) for g in steps]
        check(xt == list(times), "sidecar times equal /time")
        items = list(tree.iter("DataItem"))
        check(len(items) > 0, "the sidecar has data items")
        for item in items:
            file, dataset = item.text.strip().split(":", 1)
            check(file == os.path.basename(path), f"{item.text} names {os.path.basename(path)}")
            dims = tuple(int(d) for d in item.get("Dimensions").split())
            check(dataset in f and f[dataset].shape == dims,
                  f"{item.text} exists with shape {dims}")

    try:
        from vtkmodules.vtkIOXdmf2 import vtkXdmfReader
        from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline as pipeline
        from vtkmodules.util.numpy_support import vtk_to_numpy
    except ImportError:
        print("vtk is not installed: the VTK/ParaView XDMF reader check is skipped")
    else:
        reader = vtkXdmfReader()
        reader.SetFileName(xmf)
        reader.UpdateInformation()
        steps = reader.GetOutputInformation(0).Get(pipeline.TIME_STEPS())
        check(steps is not None and list(steps) == list(times), "VTK reads the time steps of /time")
        for k, t in enumerate(steps or []):
            reader.UpdateTimeStep(t)
            out = reader.GetOutputDataObject(0)
            names = [out.GetMetaData(b).Get(out.NAME()).split("[")[0] for b in range(out.GetNumberOfBlocks())]
            for b, name in enumerate(names):
                pts = vtk_to_numpy(out.GetBlock(b).GetPoints().GetData())
                ref = positions.get((name, k))
                check(ref is not None and pts.dtype == np.float64 and np.array_equal(
                    pts.view(np.uint64), ref.view(np.uint64)),
                    f"VTK's points of {name} at frame {k} equal h5py's bitwise")
    print(f"hdf5_check: {checks['passed']} passed, {checks['failed']} failed")
    sys.exit(1 if checks["failed"] else 0)


if __name__ == "__main__":
    main()
