"""Reference values for crates/volume/tests/seg_filter.rs (ctseg).

Run: /work/main/.venv/bin/python tools/reference/seg_filters_scipy.py
Input: a 7x6x3 (i, j, k) int16 volume v = ((37 i + 101 j + 53 k) % 97) * 20 - 900, held as numpy (k, j, i).
Prints, i fastest, the float64 results of
  scipy.ndimage.gaussian_filter(x, sigma=(0, 1, 1), truncate=1.0, mode="nearest")   (per slice, 3x3)
  scipy.ndimage.gaussian_filter(x, sigma=1, truncate=1.0, mode="nearest")           (3-D, 3x3x3)
  scipy.ndimage.median_filter(x, size=(1, 3, 3), mode="nearest")                    (per slice)
"""
import numpy as np
import scipy
from scipy import ndimage as ndi

nx, ny, nz = 7, 6, 3
k, j, i = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
v = (((37 * i + 101 * j + 53 * k) % 97) * 20 - 900).astype(np.int16)
x = v.astype(np.float64)
g2 = ndi.gaussian_filter(x, sigma=(0, 1, 1), truncate=1.0, mode="nearest")
g3 = ndi.gaussian_filter(x, sigma=1, truncate=1.0, mode="nearest")
md = ndi.median_filter(v, size=(1, 3, 3), mode="nearest")
print("# scipy", scipy.__version__)
for name, a, fmt in [("GAUSS_SLICE", g2, "{:.4f}"), ("GAUSS_3D", g3, "{:.4f}"), ("MEDIAN_SLICE", md, "{}")]:
    print(f"const {name}: [f64; {a.size}] = [")
    print(", ".join(fmt.format(float(t)) for t in a.ravel()))
    print("];")
