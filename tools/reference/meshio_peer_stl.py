"""Peer timings for jawcad-meshio's binary STL reader: trimesh and numpy-stl on the same file.

Usage (after `cargo run --release -p jawcad-meshio --example stl_speed`, which writes the file):
    .venv/bin/python tools/reference/meshio_peer_stl.py /tmp/jawcad_stl_speed.stl

trimesh.load(..., process=True) reads and merges identical vertices (its weld, the same job as ours);
numpy-stl only reads the triangle soup (no weld), so it is a lower bound for a reader in Python.
Each is timed 3 times; the best wall time and the process CPU time of that run are printed, with
the vertex count trimesh's merge gives (must equal jawcad's: 1 299 600 for the torus file).
"""

import os
import sys
import time


def best_of(fn, n=3):
    best = None
    for _ in range(n):
        c0 = time.process_time()
        t0 = time.perf_counter()
        out = fn()
        wall = time.perf_counter() - t0
        cpu = time.process_time() - c0
        if best is None or wall < best[0]:
            best = (wall, cpu, out)
    return best


def main():
    path = sys.argv[1] if len(sys.argv) > 1 else "/tmp/jawcad_stl_speed.stl"
    print(f"file {path} ({os.path.getsize(path)} bytes)")
    import trimesh
    from stl import mesh as npstl

    wall, cpu, m = best_of(lambda: trimesh.load(path, process=True))
    print(f"trimesh {trimesh.__version__} load+merge: {wall:.3f} s wall, {cpu:.2f} s CPU, "
          f"{len(m.vertices)} vertices, {len(m.faces)} faces")
    wall, cpu, m = best_of(lambda: npstl.Mesh.from_file(path))
    print(f"numpy-stl read (no weld): {wall:.3f} s wall, {cpu:.2f} s CPU, {len(m.vectors)} triangles")


if __name__ == "__main__":
    main()
