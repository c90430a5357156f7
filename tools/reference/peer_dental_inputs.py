"""Writes the peer benchmarks' dental inputs as files jawcad reads, so that jawcad's benches
(`crates/dental/examples/bench_icp.rs`, `bench_contacts.rs`) time the same meshes as
`../shared/peers/bench_icp.py` and `bench_collision.py`.

    PEERS_WORK=/work/peers-work /work/peers-work/venv/bin/python tools/reference/peer_dental_inputs.py OUT_DIR

Writes OUT_DIR/icp_target.stl, icp_source.stl (the source already moved by T_true^-1 with noise),
icp_truth.json (T_true, row-major 4x4), arch_lower.stl, arch_upper.stl and collision_poses.json
(40 poses of the upper arch: R row-major 3x3 and t).  Needs the peers' venv (numpy, scipy, vtk,
meshoptimizer, pyfqmr) and common.py from ../shared/peers."""
import json, os, struct, sys
from pathlib import Path

peers = Path(__file__).resolve().parents[3] / "shared" / "peers"
if not peers.is_dir():
    peers = Path(__file__).resolve().parents[2] / ".." / "shared" / "peers"
sys.path.insert(0, str(peers))
import numpy as np
import common


def write_stl(path, V, F):
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    with open(path, "wb") as f:
        f.write(b"peer input".ljust(80, b" "))
        f.write(struct.pack("<I", len(F)))
        tri = V[F]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        rec = np.zeros(len(F), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
        rec["n"] = n
        rec["v"] = tri
        f.write(rec.tobytes())


out = Path(sys.argv[1])
out.mkdir(parents=True, exist_ok=True)
TV, TF, SV, SF, T_true = common.icp_pair(80_000)
write_stl(out / "icp_target.stl", TV, TF)
write_stl(out / "icp_source.stl", SV, SF)
(out / "icp_truth.json").write_text(json.dumps({"T_true": T_true.tolist()}, indent=1))
(LV, LF), (UV, UF) = common.arch_meshes(80_000, "meshopt")
write_stl(out / "arch_lower.stl", LV, LF)
write_stl(out / "arch_upper.stl", UV, UF)
poses, gap = common.collision_poses(LV, UV, 40)
(out / "collision_poses.json").write_text(
    json.dumps({"gap_mm": float(gap), "poses": [{"R": R.tolist(), "t": list(map(float, t))} for R, t in poses]}, indent=1))
print("wrote", sorted(p.name for p in out.iterdir()))
