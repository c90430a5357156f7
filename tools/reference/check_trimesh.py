"""Reference figures for `jawcad mesh check` from trimesh (a peer library).

Run from the repo root:
    .venv/bin/python tools/reference/check_trimesh.py
Prints, for each real-data mesh, the figures that crates/mesh/tests/check_real_data.rs compares.
Loading uses process=False so trimesh does not merge or drop anything (the OBJ is taken as written);
a second figure set after trimesh's own vertex merge (merge_vertices, exact) is printed too.
"""
import numpy as np
import trimesh

DATA = "../shared/data"
FILES = [
    "mandible/artisynth_dynjaw/jaw_smooth.obj",
    "mandible/artisynth_dynjaw/postcan.obj",
    "dental/artisynth_badin_casts/lowerteeth_mm_derived.stl",
]

for f in FILES:
    m = trimesh.load(f"{DATA}/{f}", process=False, force="mesh")
    print(f)
    print(f"  vertices {len(m.vertices)} faces {len(m.faces)}")
    m.merge_vertices(merge_tex=True, merge_norm=True, digits_vertex=None)
    e = m.edges_unique_length
    a = np.degrees(m.face_angles)
    print(f"  merged vertices {len(m.vertices)} edges_unique {len(m.edges_unique)}")
    print(f"  watertight {m.is_watertight} winding_consistent {m.is_winding_consistent}")
    print(f"  euler {m.euler_number} bodies {m.body_count}")
    print(f"  area {m.area!r} volume {m.volume!r}")
    print(f"  extents {m.extents.tolist()!r}")
    print(f"  edge min {e.min()!r} max {e.max()!r} mean {e.mean()!r}")
    print(f"  angle min {a.min()!r} max {a.max()!r} mean {a.mean()!r}")
