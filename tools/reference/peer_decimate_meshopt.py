#!/usr/bin/env python3
"""Peer figure for `jawcad bench decimate`: meshoptimizer `simplify` on the peers' 2.6 M-triangle jaw mesh.

    PEERS_WORK=/work/peers-work python /work/shared/peers/export_inputs.py jaw_mesh     (makes the input)
    /work/peers-work/venv/bin/python tools/reference/peer_decimate_meshopt.py /work/peers-work/inputs/jaw_mesh OUT.stl

Prints the median of 3 runs and writes meshoptimizer's result as binary STL (float32), so that jawcad measures
both outputs' Hausdorff distance to the input with the same code.
"""
import sys
import time

import numpy as np
import meshoptimizer as mo

d = sys.argv[1]
V = np.fromfile(f"{d}/jaw_mesh_v.f32", dtype="<f4").reshape(-1, 3)
F = np.fromfile(f"{d}/jaw_mesh_f.u32", dtype="<u4").reshape(-1, 3)
target = int(len(F) * 0.043)
I = np.ascontiguousarray(F.ravel(), dtype=np.uint32)
Vf = np.ascontiguousarray(V, dtype=np.float32)
ts = []
for _ in range(3):
    dst = np.empty_like(I)
    t0 = time.perf_counter()
    k = mo.simplify(dst, I, Vf, target_index_count=3 * target, target_error=1.0)
    ts.append(time.perf_counter() - t0)
F2 = dst[:k].reshape(-1, 3)
print(f"meshoptimizer simplify: {len(F)} -> {len(F2)} triangles (target {target}), median {sorted(ts)[1]:.3f} s, min {min(ts):.3f} s")
tri = V[F2]
n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
rec = np.zeros(len(F2), dtype=[("n", "<f4", (3,)), ("v", "<f4", (3, 3)), ("a", "<u2")])
rec["n"] = n
rec["v"] = tri
with open(sys.argv[2], "wb") as f:
    f.write(b"meshoptimizer simplify of jaw_mesh".ljust(80, b" "))
    f.write(np.array([len(F2)], "<u4").tobytes())
    rec.tofile(f)
