#!/usr/bin/env python3
"""Read a STEP or IGES file back with gmsh (which embeds OpenCASCADE) and print what it found as JSON.

Used by crates/spline/tests/cad_readback.rs as an independent reader of jawcad's CAD export:

    .venv/bin/python tools/reference/gmsh_readback.py FILE [--samples S]

S is a JSON list of [s, t] pairs in [0, 1]^2; every surface is evaluated with gmsh.model.getValue at
(u, v) = (u0 + s (u1 - u0), v0 + t (v1 - v0)) over its parametrisation bounds. Printed (stdout, one
JSON object): the gmsh version, number of entities per dimension, per volume its tag,
name, volume (occ.getMass), bounding box, boundary surfaces and whether that boundary is closed (every
boundary curve of its surfaces used exactly twice, or by one surface twice: a seam), per surface its
tag, name, parametrisation bounds and sampled points, and the warnings and errors gmsh logged.
gmsh version used for the recorded figures: 4.15.2 (pinned in tools/reference/requirements.txt).
"""

import json
import os
import sys
from collections import Counter

import gmsh


def main():
    args = sys.argv[1:]
    if not args:
        print(__doc__, file=sys.stderr)
        return 2
    path = args[0]
    samples = []
    if "--samples" in args:
        samples = json.loads(args[args.index("--samples") + 1])

    # OpenCASCADE's IGES reader prints to the C-level stdout: send fd 1 to stderr while gmsh works,
    # so that stdout carries only the JSON.
    sys.stdout.flush()
    json_out = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)
    gmsh.initialize(["-noenv"])
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.logger.start()
    out = {"file": path, "gmsh": gmsh.__version__}
    try:
        gmsh.model.occ.importShapes(path, highestDimOnly=False)
        gmsh.model.occ.synchronize()
    except Exception as exc:  # noqa: BLE001 - report the failure as data
        out["import_error"] = str(exc)
    out["entities"] = {str(d): len(gmsh.model.getEntities(d)) for d in range(4)}

    def name(dim, tag):
        try:
            return gmsh.model.getEntityName(dim, tag)
        except Exception:  # noqa: BLE001
            return ""

    volumes = []
    for dim, tag in gmsh.model.getEntities(3):
        faces = [t for _, t in gmsh.model.getBoundary([(dim, tag)], combined=False, oriented=False)]
        uses = Counter()
        for f in faces:
            for _, c in gmsh.model.getBoundary([(2, f)], combined=False, oriented=False):
                uses[abs(c)] += 1
        closed = len(faces) > 0 and all(n == 2 for n in uses.values())
        volumes.append(
            {
                "tag": tag,
                "name": name(dim, tag),
                "volume": gmsh.model.occ.getMass(dim, tag),
                "bbox": list(gmsh.model.getBoundingBox(dim, tag)),
                "surfaces": faces,
                "curves": len(uses),
                "closed": closed,
            }
        )
    out["volumes"] = volumes

    surfaces = []
    for dim, tag in gmsh.model.getEntities(2):
        lo, hi = gmsh.model.getParametrizationBounds(dim, tag)
        params = []
        for s, t in samples:
            params += [lo[0] + s * (hi[0] - lo[0]), lo[1] + t * (hi[1] - lo[1])]
        pts = gmsh.model.getValue(dim, tag, params) if params else []
        surfaces.append(
            {
                "tag": tag,
                "name": name(dim, tag),
                "bounds": [list(lo), list(hi)],
                "points": [list(pts[i : i + 3]) for i in range(0, len(pts), 3)],
            }
        )
    out["surfaces"] = surfaces
    log = gmsh.logger.get()
    out["warnings"] = [m for m in log if m.lower().startswith("warning")]
    out["errors"] = [m for m in log if m.lower().startswith("error")]
    gmsh.logger.stop()
    gmsh.finalize()
    json_out.write(json.dumps(out) + "\n")
    json_out.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
