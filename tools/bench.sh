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
cargo build --release -p jawcad-cli -p jawcad-meshio -p jawcad-mesh -p jawcad-spline -p jawcad-plate --examples --bins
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

echo "== plate design, case file read to plate and report written (10-hole phantom case), every step"
"$T/examples/bench_plate"
SHARED="$PWD/../shared"
if [ -f "$SHARED/cases/jaw_smooth_left_body/C1.mrk.json" ]; then
  D=$(mktemp -d)
  cat > "$D/case.toml" <<TOML
version = 1
bone = "$SHARED/data/mandible/artisynth_dynjaw/jaw_smooth.obj"
[points]
c1 = "$SHARED/cases/jaw_smooth_left_body/C1.mrk.json"
c2 = "$SHARED/cases/jaw_smooth_left_body/C2.mrk.json"
holes = "$SHARED/cases/jaw_smooth_left_body/holes.mrk.json"
[plate]
width_mm = 4.62
thickness_mm = 2.0
[holes]
diameter_mm = 2.4
boss_diameter_mm = 7.0
[countersink]
shaft_diameter_mm = 2.4
head_diameter_mm = 4.2
head_height_mm = 1.0
head_angle_deg = 90.0
TOML
  echo "== plate design on the shared real case (jaw_smooth_left_body, 6 holes)"
  "$T/examples/bench_plate" "$D/case.toml"
fi

echo "== boolean: 10 countersunk holes out of a ~21 k-triangle curved plate"
"$T/examples/bench_boolean"
if "$PEERS_PYTHON" -c "import manifold3d" 2>/dev/null; then
  "$PEERS_PYTHON" tools/reference/boolean_peer.py
fi

echo "== cubic smoothing spline (csaps semantics), 1e3 .. 1e6 points in 3-D"
if [ -x .venv/bin/python ]; then
  .venv/bin/python tools/reference/spline_peer_bench.py /tmp/jawcad_spline_bench 3
  "$T/examples/bench_spline" /tmp/jawcad_spline_bench
else
  "$T/examples/bench_spline"
fi
