#!/usr/bin/env python3
"""Independent reference figures for every mesh under ../shared/data, computed with trimesh.

Run from the repo root:
    .venv/bin/python tools/reference/trimesh_real_data.py ../shared/data > crates/cli/tests/data/trimesh_real_data.json

The JSON is committed; `crates/cli/tests/real_data.rs` compares `jawcad mesh check` against it.
Loading uses process=False (no merging, nothing removed) so that vertex and face counts are the file's;
topology figures come from a copy with vertices merged exactly (digits_vertex=None keeps full precision).
"""
import glob
import json
import os
import sys

import numpy as np
import trimesh


def figures(path):
    raw = trimesh.load(path, process=False, force="mesh", maintain_order=True)
    v = np.asarray(raw.vertices, dtype=np.float64)
    f = np.asarray(raw.faces, dtype=np.int64)
    if path.lower().endswith(".obj") and "teeth" in os.path.basename(path):
        pass
    # exact weld: identical coordinates become one vertex (what jawcad's readers and repair do)
    uniq, inv = np.unique(v, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    fw = inv[f]
    m = trimesh.Trimesh(vertices=uniq, faces=fw, process=False)
    # unique undirected edges
    e = np.sort(m.edges, axis=1)
    ue, counts = np.unique(e, axis=0, return_counts=True)
    lengths = np.linalg.norm(m.vertices[ue[:, 0]] - m.vertices[ue[:, 1]], axis=1)
    angles = np.degrees(m.face_angles)
    area_faces = m.area_faces
    # face-connected components (sharing an edge) and vertex-connected components
    face_comp = trimesh.graph.connected_components(m.face_adjacency, nodes=np.arange(len(m.faces)), min_len=1)
    vert_comp = trimesh.graph.connected_components(ue, nodes=np.unique(fw), min_len=1)
    sorted_faces = np.sort(fw, axis=1)
    n_dup = len(sorted_faces) - len(np.unique(sorted_faces, axis=0))
    out = {
        "file": os.path.relpath(path, sys.argv[1]),
        "file_vertices": int(len(v)),
        "triangles": int(len(f)),
        "welded_vertices": int(len(uniq)),
        "referenced_vertices": int(len(np.unique(fw))),
        "watertight": bool(m.is_watertight),
        "winding_consistent": bool(m.is_winding_consistent),
        "euler_number": int(m.euler_number),
        "edges": int(len(ue)),
        "boundary_edges": int((counts == 1).sum()),
        "non_manifold_edges": int((counts > 2).sum()),
        "face_components": int(len(face_comp)),
        "vertex_components": int(len(vert_comp)),
        "area_mm2": float(m.area),
        "signed_volume_mm3": float(m.volume),
        "bounds_min": [float(x) for x in m.bounds[0]],
        "bounds_max": [float(x) for x in m.bounds[1]],
        "edge_length": {"min": float(lengths.min()), "max": float(lengths.max()), "mean": float(lengths.mean())},
        "angle_deg": {"min": float(np.nanmin(angles)), "max": float(np.nanmax(angles)), "mean": float(np.nanmean(angles))},
        "zero_area_triangles": int((area_faces <= 0.0).sum()),
        "duplicate_triangles": int(n_dup),
    }
    return out


def main():
    root = sys.argv[1]
    files = sorted(glob.glob(os.path.join(root, "**", "*.obj"), recursive=True)
                   + glob.glob(os.path.join(root, "**", "*.stl"), recursive=True))
    res = {
        "generator": "tools/reference/trimesh_real_data.py",
        "command": ".venv/bin/python tools/reference/trimesh_real_data.py ../shared/data",
        "trimesh": trimesh.__version__,
        "numpy": np.__version__,
        "meshes": [figures(p) for p in files],
    }
    json.dump(res, sys.stdout, indent=1)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
