#!/usr/bin/env python3
"""Peer for crates/mesh/examples/surface_decimate_bench.rs: runs meshoptimizer's `simplify`
(PyPI `meshoptimizer`, single-threaded C++) on the bench input and writes its output for the bench
to measure with jawcad's own distance (same measure for both).

    .venv/bin/pip install meshoptimizer
    cargo run --release -p jawcad-mesh --example surface_decimate_bench -- --export /tmp/surface_bench
    .venv/bin/python tools/reference/surface_meshopt_peer.py /tmp/surface_bench
    cargo run --release -p jawcad-mesh --example surface_decimate_bench -- --export /tmp/surface_bench

Input: DIR/input.pos (f64 xyz, little-endian), DIR/input.tri (u32 triples). Output: DIR/meshopt.pos,
DIR/meshopt.tri (unreferenced vertices removed). Prints the best wall time of 3 runs.
"""
import sys
import time

import numpy as np
import meshoptimizer as mo

TARGET_TRIANGLES = 113_000


def main() -> None:
    d = sys.argv[1] if len(sys.argv) > 1 else "/tmp/surface_bench"
    pos = np.fromfile(f"{d}/input.pos", dtype="<f8").reshape(-1, 3)
    tri = np.fromfile(f"{d}/input.tri", dtype="<u4")
    v32 = np.ascontiguousarray(pos.astype(np.float32))
    idx = np.ascontiguousarray(tri.astype(np.uint32))
    best = float("inf")
    best_cpu = float("inf")
    n = 0
    dest = np.zeros_like(idx)
    err = np.zeros(1, dtype=np.float32)
    for _ in range(3):
        t = time.perf_counter()
        c = time.process_time()
        # target_error 1.0 (relative to the mesh extent) = no error limit: stop at the count.
        n = mo.simplify(dest, idx, v32, target_index_count=3 * TARGET_TRIANGLES, target_error=1.0,
                        result_error=err)
        best = min(best, time.perf_counter() - t)
        best_cpu = min(best_cpu, time.process_time() - c)
    out = dest[:n].reshape(-1, 3)
    used = np.unique(out)
    remap = np.full(len(pos), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    pos[used].astype("<f8").tofile(f"{d}/meshopt.pos")
    remap[out].astype("<u4").tofile(f"{d}/meshopt.tri")
    print(f"meshoptimizer simplify: {len(tri) // 3} -> {n // 3} triangles in {best:.3f} s wall, "
          f"{best_cpu:.3f} s CPU (best of 3, single-threaded), result_error {err[0]:.3e} (relative)")


if __name__ == "__main__":
    main()
