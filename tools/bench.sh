#!/usr/bin/env bash
# Speed figures of the foundation's hot paths, each beside its peer's figure from the same run.
#   bash tools/bench.sh            (release build; needs .venv from .ci/run for the Python peers)
# The decimation benchmark uses the peers' own 2.6 M-triangle marching-cubes jaw mesh when
# $PEERS_WORK/inputs/jaw_mesh exists (made by `PEERS_WORK=... python ../shared/peers/export_inputs.py jaw_mesh`
# in a venv with the peers' requirements); meshoptimizer must be importable by $PEERS_PYTHON.
set -euo pipefail
cd "$(dirname "$0")/.."
PEERS_WORK="${PEERS_WORK:-$PWD/../peers-work}"
PEERS_PYTHON="${PEERS_PYTHON:-$PEERS_WORK/venv/bin/python}"
cargo build --release -p jawcad-cli -p jawcad-meshio -p jawcad-mesh --examples --bins
T="${CARGO_TARGET_DIR:-target}/release"

echo "== STL read + exact weld, 2.6 M-triangle binary STL (torus)"
"$T/examples/stl_speed"
[ -x .venv/bin/python ] && .venv/bin/python tools/reference/meshio_peer_stl.py /tmp/jawcad_stl_speed.stl

echo "== closest point (100 k triangles, 2 M queries) and self-intersections (1 M triangles)"
"$T/examples/query_bench" closest
"$T/examples/query_bench" selfint

JAW="$PEERS_WORK/inputs/jaw_mesh"
if [ -f "$JAW/jaw_mesh.stl" ] && [ -x "$PEERS_PYTHON" ]; then
  echo "== decimation of the peers' 2.6 M-triangle marching-cubes jaw to 4.3 %"
  "$T/jawcad" mesh decimate "$JAW/jaw_mesh.stl" -o /tmp/jawcad_decimated.stl --ratio 0.043
  "$PEERS_PYTHON" tools/reference/peer_decimate_meshopt.py "$JAW" /tmp/meshopt_decimated.stl
  echo "-- Hausdorff to the input (same measure for both: vertices + 0.5 mm face samples, both directions)"
  "$T/jawcad" --quiet mesh distance "$JAW/jaw_mesh.stl" /tmp/jawcad_decimated.stl --face-spacing 0.5
  "$T/jawcad" --quiet mesh distance "$JAW/jaw_mesh.stl" /tmp/meshopt_decimated.stl --face-spacing 0.5
else
  echo "== decimation: $JAW/jaw_mesh.stl or $PEERS_PYTHON missing; using the procedural bench input"
  "$T/examples/surface_decimate_bench"
fi
