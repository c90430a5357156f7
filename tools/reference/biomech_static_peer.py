"""Independent peer for jawcad-biomech's default case (numpy/LAPACK, moments about the frame origin).

Reads the attachments straight from shared/data/refs/artisynth_dynjaw_masticatory_muscles.csv
(insertion columns, y negated into the plate paper's frame), Table 1 of the plate paper typed in,
and the load case of LoadCase::paper_right_molar(). Run from the repo root:
    .venv/bin/python tools/reference/biomech_static_peer.py
"""
import csv
import numpy as np

CSV = "../shared/data/refs/artisynth_dynjaw_masticatory_muscles.csv"
TABLE1 = {  # paper name -> (csv code, force N)
    "SMR": ("RSM", [-28.38, 57.44, 121.19]), "DMR": ("RDM", [-32.08, -21.03, 44.53]),
    "MPR": ("RMP", [71.36, 54.77, 116.14]), "ATR": ("RAT", [-17.19, 5.07, 113.96]),
    "MTR": ("RMT", [-14.01, -31.55, 52.81]), "PTR": ("RPT", [-9.28, -38.14, 21.14]),
    "ILPR": ("RIP", [12.63, 15.17, -3.49]), "MPL": ("LMP", [-50.97, 39.12, 82.96]),
    "ATL": ("LAT", [13.65, 4.03, 90.54]), "MTL": ("LMT", [14.22, -32.03, 53.61]),
    "PTL": ("LPT", [6.13, -25.21, 13.98]), "ILPL": ("LIP", [-27.35, 32.87, -7.56]),
}
rows = {r["muscle"]: r for r in csv.DictReader(open(CSV))}
B = np.array([-27.380, 10.219, 49.154])
CL = np.array([55.096, -31.519, 84.100])
CR = np.array([-55.096, -31.519, 84.100])
al, be, ga = np.radians([100.0, 70.0, 90.0])
F = np.zeros(3)
M = np.zeros(3)
for code, f in TABLE1.values():
    r = rows[code]
    p = np.array([float(r["insertion_x_mm"]), -float(r["insertion_y_mm"]), float(r["insertion_z_mm"])])
    F += f
    M += np.cross(p, f)
A = np.zeros((9, 9))
for k, p in enumerate([B, CL, CR]):
    for j in range(3):
        e = np.zeros(3)
        e[j] = 1.0
        A[0:3, 3 * k + j] = e
        A[3:6, 3 * k + j] = np.cross(p, e)
A[6, 1], A[6, 2] = -np.sin(al), np.cos(al)
A[7, 0], A[7, 2] = -np.sin(be), np.cos(be)
A[8, 3], A[8, 5] = -np.sin(ga), np.cos(ga)
x = np.linalg.solve(A, np.concatenate([-F, -M, np.zeros(3)]))
t, l, r = np.linalg.norm(x[0:3]), np.linalg.norm(x[3:6]), np.linalg.norm(x[6:9])
print("T", x[0:3].tolist(), "CL", x[3:6].tolist(), "CR", x[6:9].tolist())
print(f"|T| = {t:.9f}  |CL| = {l:.9f}  |CR| = {r:.9f}  ratio = {(l + r) / t:.12f}")
