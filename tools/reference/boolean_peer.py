"""Reference figures for jawcad's mesh boolean from manifold3d (Apache-2.0).

Builds the same curved plate and countersunk cutters as
crates/mesh/tests/boolean_util/mod.rs (same grid, same triangles, same cutter profile and spin),
computes plate - (cutter_1 u ... u cutter_10) with manifold3d and prints the volume, genus and
triangle count that crates/mesh/tests/boolean_peer.rs compares against, and the median time of
the difference (inputs pre-imported, as bench_boolean.py's "A-B + to_mesh").  With --peers it also
times manifold3d on the peers' exported input (/work/peers-work/inputs/boolean/*.stl raw files).

    /work/peers-work/venv/bin/python tools/reference/boolean_peer.py [--peers DIR]

Needs numpy and manifold3d==3.5.4 (pip install manifold3d==3.5.4).
"""
import sys, time, statistics, math
import numpy as np
import manifold3d as m3

PLATE_L, PLATE_T, PLATE_W, PLATE_R = 126.0, 2.0, 6.0, 40.0
PLATE_N = (277, 5, 14)
HOLE_SEG = 48
PROFILE = [(1.0, -1.0), (1.0, 1.2), (2.0, 2.2), (1.0, 2.2), (1.0, 3.0)]


def bend(p):
    th = p[0] / PLATE_R
    r = PLATE_R + p[1]
    return (r * math.sin(th), r * math.cos(th) - PLATE_R, p[2])


def plate():
    n = PLATE_N
    lo = (-PLATE_L / 2, 0.0, -PLATE_W / 2)
    hi = (PLATE_L / 2, PLATE_T, PLATE_W / 2)
    coord = lambda k, i: lo[k] + (hi[k] - lo[k]) * i / n[k]
    pos, index, tris = [], {}, []

    def vid(g):
        if g not in index:
            pos.append((coord(0, g[0]), coord(1, g[1]), coord(2, g[2])))
            index[g] = len(pos) - 1
        return index[g]

    for k in range(3):
        u, v = (k + 1) % 3, (k + 2) % 3
        for side in range(2):
            for i in range(n[u]):
                for j in range(n[v]):
                    def g(a, b):
                        c = [0, 0, 0]; c[k] = side * n[k]; c[u] = a; c[v] = b
                        return tuple(c)
                    q = [vid(g(i, j)), vid(g(i + 1, j)), vid(g(i + 1, j + 1)), vid(g(i, j + 1))]
                    if side == 1:
                        tris += [(q[0], q[1], q[2]), (q[0], q[2], q[3])]
                    else:
                        tris += [(q[0], q[2], q[1]), (q[0], q[3], q[2])]
    return np.array([bend(p) for p in pos]), np.array(tris)


def cutter(x, spin):
    th = x / PLATE_R
    a = np.array([math.sin(th), math.cos(th), 0.0])
    u = np.array([math.cos(th), -math.sin(th), 0.0])
    w = np.array([0.0, 0.0, 1.0])
    o = np.array([0.0, -PLATE_R, 0.0])
    m = HOLE_SEG
    pos = []
    for rho, h in PROFILE:
        for s in range(m):
            phi = spin + 2 * math.pi * s / m
            pos.append(o + a * (PLATE_R + h) + (u * math.cos(phi) + w * math.sin(phi)) * rho)
    bottom = len(pos); pos.append(o + a * (PLATE_R + PROFILE[0][1]))
    top = len(pos); pos.append(o + a * (PLATE_R + PROFILE[-1][1]))
    tris = []
    for s in range(m):
        t = (s + 1) % m
        tris.append((bottom, t, s))
        for r in range(len(PROFILE) - 1):
            b0, b1 = r * m, (r + 1) * m
            tris += [(b0 + s, b0 + t, b1 + t), (b0 + s, b1 + t, b1 + s)]
        b = (len(PROFILE) - 1) * m
        tris.append((top, b + s, b + t))
    V, F = np.array(pos), np.array(tris)
    tri = V[F]
    vol = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6
    if vol < 0:
        F = F[:, [0, 2, 1]]
    return V, F


def manifold(V, F):
    return m3.Manifold(m3.Mesh(vert_properties=np.ascontiguousarray(V, np.float32),
                               tri_verts=np.ascontiguousarray(F, np.uint32)))


def timed(fn, n=9):
    ts = []
    for _ in range(n):
        t0 = time.perf_counter(); r = fn(); ts.append(time.perf_counter() - t0)
    return statistics.median(ts), r


def main():
    PV, PF = plate()
    cut = [cutter(-54.0 + 12.0 * k, 0.01 + 0.003 * k) for k in range(10)]
    a = manifold(PV, PF)
    tool = m3.Manifold.compose([manifold(V, F) for V, F in cut])
    print(f"manifold3d {m3.__version__ if hasattr(m3, '__version__') else '3.5.4'}")
    print(f"plate: {len(PF)} triangles, volume {a.volume():.6f}, genus {a.genus()}")
    med, r = timed(lambda: (lambda x: (x.to_mesh(), x))(a - tool)[1])
    print(f"rust-equivalent plate - 10 cutters: volume {r.volume():.6f} mm^3, genus {r.genus()}, "
          f"{r.num_tri()} triangles, median {med * 1e3:.2f} ms (A-B + to_mesh, pre-imported)")
    if "--peers" in sys.argv:
        d = sys.argv[sys.argv.index("--peers") + 1]
        ld = lambda s, dt: np.fromfile(f"{d}/{s}", dtype=dt).reshape(-1, 3)
        pa = manifold(ld("plate_v.f64", "<f8"), ld("plate_f.u32", "<u4"))
        pb = manifold(ld("tool_10holes_v.f64", "<f8"), ld("tool_10holes_f.u32", "<u4"))
        med, r = timed(lambda: (lambda x: (x.to_mesh(), x))(pa - pb)[1])
        print(f"peers' plate - 10 holes: volume {r.volume():.6f} mm^3, genus {r.genus()}, "
              f"{r.num_tri()} triangles, median {med * 1e3:.2f} ms")


if __name__ == "__main__":
    main()
