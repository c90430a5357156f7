"""Reference counts, area and volume of the real meshes in ../shared/data, by trimesh, for
crates/meshio/tests/real_data.rs.

    .venv/bin/python tools/reference/meshio_real_data.py

OBJ is loaded with process=False (vertices kept as in the file); STL with process=True, which merges
bit-identical vertices as jawcad's STL reader does.
"""

import os
import trimesh

root = os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "data")
files = [
    ("mandible/artisynth_dynjaw/jaw_smooth.obj", False),
    ("dental/artisynth_badin_casts/lowerteeth_mm_derived.stl", True),
    ("dental/artisynth_badin_casts/upperteeth_mm_derived.stl", True),
]
for rel, process in files:
    m = trimesh.load(os.path.join(root, rel), process=process, force="mesh")
    print(f"{rel}: vertices {len(m.vertices)} faces {len(m.faces)} area {m.area!r} volume {m.volume!r}")
