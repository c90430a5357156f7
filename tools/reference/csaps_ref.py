#!/usr/bin/env python3
"""Reference values for jawcad-spline, printed as JSON on stdout.

  csaps 1.3.3 (Python port of MATLAB csaps):   csaps.CubicSmoothingSpline(x, Y, weights, smooth,
                                                normalizedsmooth)  -> fitted values at the sites,
                                                values at other sites, the p it used.
  scipy CubicSpline(bc_type='not-a-knot')       (MATLAB `spline`) -> value, 1st and 2nd derivative.

Usage (from the repo root):
  .venv/bin/python tools/reference/csaps_ref.py > crates/spline/tests/data/csaps_ref.json

All inputs are made with plain IEEE double arithmetic (+, -, *, /, floor; no transcendental
functions), so the Rust test regenerates the large case bit for bit from `gen(kind, n)`; the small
cases also store their inputs.  Values are printed with repr() (exact round trip).
"""
import json, math, sys
import numpy as np
import csaps, scipy
from scipy.interpolate import CubicSpline

PHI = 0.6180339887498949       # golden-ratio fraction: low-discrepancy "noise"
SQ2 = 0.41421356237309515      # sqrt(2) - 1


def frac(v):
    return v - math.floor(v)


def gen(kind, n):
    """Sites x (strictly increasing, uneven) and n x 3 values Y (mm scale), deterministic.
    kind 'arch': arch-shaped curve ~ 100 mm with +-0.05 mm pseudo-noise.
    kind 'index': same curve, sites 1..n (the plate paper's ns)."""
    x, Y = [], []
    for i in range(n):
        xi = float(i + 1) if kind == "index" else i * 1.0 + 0.45 * frac(i * PHI)
        t = (2.0 * i) / (n - 1) - 1.0 if n > 1 else 0.0           # -1..1
        e1 = 0.1 * (frac(i * PHI) - 0.5)                           # +-0.05 mm
        e2 = 0.1 * (frac(i * SQ2) - 0.5)
        e3 = 0.1 * (frac(i * (PHI + SQ2)) - 0.5)
        Y.append([45.0 * t * (1.0 - 0.15 * t * t) + e1,
                  60.0 * t * t - 8.0 * t * t * t * t + e2,
                  5.0 * t * (1.0 - t * t) + 12.0 + e3])
        x.append(xi)
    return x, Y


def other_sites(x, k=7):
    """Sites between the data sites plus extrapolation on both sides."""
    x = np.asarray(x)
    # extrapolate by a little more than one end interval on each side (far extrapolation of a cubic
    # amplifies round-off in the end piece's coefficients by the distance cubed)
    inner = [x[0] + (x[-1] - x[0]) * (j + 0.37) / k for j in range(k)]
    mids = [(x[i] + x[i + 1]) / 2 for i in range(0, len(x) - 1, max(1, (len(x) - 1) // 5))]
    return [float(x[0] - 1.3 * (x[1] - x[0])), *map(float, inner), *map(float, mids),
            float(x[-1] + 1.7 * (x[-1] - x[-2]))]


def rows(a):
    """(dim, n) array -> list of n rows."""
    return np.asarray(a).T.tolist()


def csaps_case(name, x, Y, smooth=None, weights=None, normalized=False, store_inputs=True,
               site_stride=1, gen_kind=None):
    X = np.asarray(x, float); Ya = np.asarray(Y, float).T            # (3, n)
    s = csaps.CubicSmoothingSpline(X, Ya, weights=weights, smooth=smooth, normalizedsmooth=normalized)
    at = other_sites(x)
    idx = list(range(0, len(x), site_stride))
    if idx[-1] != len(x) - 1:
        idx.append(len(x) - 1)
    fit = np.asarray(s(X)).T
    case = dict(name=name, n=len(x), smooth=smooth, weights=weights, normalized=normalized,
                p=float(s.smooth), site_index=idx, fitted=fit[idx].tolist(),
                at=at, values_at=rows(s(np.asarray(at))))
    if store_inputs:
        case.update(x=list(x), y=[list(r) for r in Y])
    else:
        case.update(gen=gen_kind, x_sum=float(np.sum(X)), y_sum=float(np.sum(Ya)))
    return case


def interp_case(name, x, Y):
    X = np.asarray(x, float); Ya = np.asarray(Y, float)
    cs = CubicSpline(X, Ya, bc_type="not-a-knot", axis=0)
    at = other_sites(x)
    return dict(name=name, x=list(x), y=[list(r) for r in Y], at=at,
                value=cs(at).tolist(), d1=cs(at, 1).tolist(), d2=cs(at, 2).tolist())


def main():
    out = dict(command="tools/reference/csaps_ref.py", csaps=csaps.__version__, scipy=scipy.__version__,
               numpy=np.__version__, csaps_cases=[], interp_cases=[], polyline_cases=[])
    C = out["csaps_cases"]
    x, Y = gen("arch", 14)
    for p in (0.0, 1e-4, 0.05, 0.3, 0.5, 0.8, 0.97, 0.9999, 1.0):
        C.append(csaps_case(f"arch14_p{p}", x, Y, smooth=p))
    C.append(csaps_case("arch14_auto", x, Y))
    w = [0.5 + frac(i * SQ2) * 2.0 for i in range(14)]
    C.append(csaps_case("arch14_weights_p0.6", x, Y, smooth=0.6, weights=w))
    C.append(csaps_case("arch14_weights_p0", x, Y, smooth=0.0, weights=w))
    C.append(csaps_case("arch14_weights_auto", x, Y, weights=w))
    C.append(csaps_case("arch14_normalized_auto", x, Y, normalized=True))
    C.append(csaps_case("arch14_normalized_0.3_weights", x, Y, smooth=0.3, weights=w, normalized=True))
    # uneven sites with strong clumping (a factor of 200 between intervals), mm-scale sites
    xs = [0.0, 0.05, 0.1, 3.0, 3.02, 7.5, 8.0, 14.0, 14.1, 20.0]
    _, Yu = gen("arch", len(xs))
    C.append(csaps_case("clumped10_auto", xs, Yu))
    C.append(csaps_case("clumped10_p0.2", xs, Yu, smooth=0.2))
    C.append(csaps_case("clumped10_p0.999", xs, Yu, smooth=0.999))
    # index parametrisation, the paper's ns = 1..n
    xi, Yi = gen("index", 9)
    C.append(csaps_case("index9_auto", xi, Yi))
    C.append(csaps_case("index9_p0.4", xi, Yi, smooth=0.4))
    # n = 2 and n = 3
    x2, Y2 = [1.0, 2.5], [[1.0, 2.0, 3.0], [4.0, -1.0, 0.5]]
    C.append(csaps_case("n2_auto", x2, Y2))
    C.append(csaps_case("n2_p0.3", x2, Y2, smooth=0.3))
    x3, Y3 = [0.0, 1.0, 3.0], [[1.0, 2.0, 3.0], [4.0, -1.0, 0.5], [2.0, 0.0, 1.0]]
    for p in (None, 0.0, 0.5, 1.0):
        C.append(csaps_case(f"n3_p{p}", x3, Y3, smooth=p))
    C.append(csaps_case("n3_weights_p0.5", x3, Y3, smooth=0.5, weights=[1.0, 3.0, 0.5]))
    # large n, regenerated in the test
    xl, Yl = gen("arch", 20000)
    for p in (None, 0.9, 0.3):
        C.append(csaps_case(f"arch20000_p{p}", xl, Yl, smooth=p, store_inputs=False, site_stride=397,
                            gen_kind="arch"))
    xl, Yl = gen("index", 3000)
    C.append(csaps_case("index3000_auto", xl, Yl, store_inputs=False, site_stride=97, gen_kind="index"))

    I = out["interp_cases"]
    for n in (2, 3, 4, 5, 14):
        x, Y = gen("arch", n)
        I.append(interp_case(f"arch{n}", x, Y))
    I.append(interp_case("clumped10", xs, Yu))

    # interpolate_polyline: ns = 1..n, q points per interval
    P = out["polyline_cases"]
    for n, q in ((6, 4), (3, 2), (2, 3)):
        xi, Yi = gen("index", n)
        cs = CubicSpline(np.asarray(xi), np.asarray(Yi), bc_type="not-a-knot", axis=0)
        ns = [xi[i] + (xi[i + 1] - xi[i]) * k / (q + 1) for i in range(n - 1) for k in range(q + 1)] + [xi[-1]]
        P.append(dict(name=f"index{n}_q{q}", n=n, q=q, points=[list(r) for r in Yi], expected=cs(ns).tolist()))
    json.dump(out, sys.stdout, separators=(",", ":"))
    print()


if __name__ == "__main__":
    main()
