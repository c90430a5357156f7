"""Peer timings for crates/volume/examples/bench_seg.rs (ctseg): scipy.ndimage on the same volume.

Run: /work/peers-work/venv/bin/python tools/reference/seg_bench_scipy.py /work/peers-work/data/jaw_400x512x512.npy [repeats]
Stages as in bench_seg: gaussian_filter(sigma=(0,1,1), truncate=1.0) per slice (float32 output, then
rounded to int16), median_filter(size=(1,3,3)), threshold > 450, label (6-connectivity) and keep the
largest component. Prints wall and CPU (process_time) milliseconds, best of the repeats.
"""
import sys, time
import numpy as np
import scipy
from scipy import ndimage as ndi

path = sys.argv[1]
reps = int(sys.argv[2]) if len(sys.argv) > 2 else 3
vol = np.load(path)
print(f"# {path}: {vol.shape} {vol.dtype}; numpy {np.__version__}, scipy {scipy.__version__} (single-threaded)")

def bench(name, f):
    best, best_cpu, out = float("inf"), float("inf"), None
    for _ in range(reps):
        t, c = time.perf_counter(), time.process_time()
        out = f()
        best = min(best, time.perf_counter() - t)
        best_cpu = min(best_cpu, time.process_time() - c)
    print(f"{name:<44} {best*1e3:8.1f} ms wall, {best_cpu*1e3:6.0f} ms CPU (best of {reps})")
    return out, best

def gauss():
    g = ndi.gaussian_filter(vol, sigma=(0, 1, 1), truncate=1.0, mode="nearest", output=np.float32)
    return np.rint(g).astype(np.int16)

g, tg = bench("scipy gaussian_filter (0,1,1) trunc 1 + rint", gauss)
m, tm = bench("scipy median_filter size (1,3,3)", lambda: ndi.median_filter(g, size=(1, 3, 3), mode="nearest"))
b, tt = bench("numpy m > 450 -> uint8", lambda: (m > 450).view(np.uint8))
def largest():
    lab, n = ndi.label(b)
    sz = np.bincount(lab.ravel())
    sz[0] = 0
    return (lab == sz.argmax()).view(np.uint8), n
(k, n), tk = bench("scipy label (6-conn) + keep largest", largest)
print(f"{'TOTAL gaussian+median+threshold+largest':<44} {(tg+tm+tt+tk)*1e3:8.1f} ms")
print(f"#   {n} components, largest {int(k.sum())} voxels")
