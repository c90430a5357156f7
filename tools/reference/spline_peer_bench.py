#!/usr/bin/env python3
"""Peer timing for jawcad-spline's smoothing-spline benchmark, on the peers' own benchmark data.

For each n in /work/shared/peers/common.py SPLINE_SIZES (1e3 .. 1e6): the noisy 3-D arch of
`common.spline_polyline(n)` (chord-length sites s, points P (3, n)) and `p = common.spline_smooth_p(s)`,
exactly as /work/shared/peers/bench_spline.py times csaps.  Writes, little-endian, no header:
  DIR/spline_<n>_s.f64      n sites
  DIR/spline_<n>_P.f64      n x 3 points, row-major (point i = x, y, z)
  DIR/spline_<n>_p.txt      the smoothing parameter, repr()
  DIR/spline_<n>_csaps.f64  csaps's fitted values at the sites, n x 3 row-major
and prints the median wall time of `csaps.csaps(s, P, s, smooth=p)` (fit + evaluation at the sites,
all 3 coordinates vectorised), one line per n.

Usage (from the repo root; then run the Rust side on the same files in the same session):
  .venv/bin/python tools/reference/spline_peer_bench.py /tmp/spline_bench [repeats]
  cargo run --release -p jawcad-spline --example bench_spline -- /tmp/spline_bench
"""
import os, sys, time, statistics, tempfile

out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.join(tempfile.gettempdir(), "spline_bench")
repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 5
os.makedirs(out_dir, exist_ok=True)
# common.py makes its work folders at import; keep them out of the repo.
os.environ.setdefault("PEERS_WORK", os.path.join(out_dir, "peers-work"))
sys.path.insert(0, os.environ.get("PEERS_DIR", "/work/shared/peers"))
import numpy as np
import common
import csaps

print(f"# csaps {csaps.__version__}, numpy {np.__version__}; data: common.spline_polyline(n), p = common.spline_smooth_p(s)")
print(f"# {'n':>9} | {'csaps fit+eval ms (median of %d)' % repeats} | p")
for n in common.SPLINE_SIZES:
    s, P = common.spline_polyline(n)
    p = float(common.spline_smooth_p(s))
    base = os.path.join(out_dir, f"spline_{n}")
    np.ascontiguousarray(s, "<f8").tofile(base + "_s.f64")
    np.ascontiguousarray(P.T, "<f8").tofile(base + "_P.f64")
    with open(base + "_p.txt", "w") as f:
        f.write(repr(p) + "\n")
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter(); Y = csaps.csaps(s, P, s, smooth=p); ts.append(time.perf_counter() - t0)
    np.ascontiguousarray(np.asarray(Y).T, "<f8").tofile(base + "_csaps.f64")
    print(f"  {n:>9} | {1e3 * statistics.median(ts):12.3f} | {p!r}", flush=True)
