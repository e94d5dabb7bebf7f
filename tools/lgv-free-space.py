#!/usr/bin/env python3
"""The LGV's propagation (glsl/lgv_propagate.comp, re-emission about the face direction: mode "w"; about the face
normal as Kaplanyan: mode "n") in free space, on the CPU: one VPL of flux 1 (a clamped-cosine lobe facing +y) in
the middle of a grid large enough that nothing reaches its sides, K steps, then the irradiance the lookup
(composite.comp, without the trilinear blend) gives on the plane R cells above the VPL, facing it, against the
exact Phi / pi cos(theta_e) cos(theta_r) / d^2, at receivers 0, 4 and 8 cells off the axis. Usage:
tools/lgv-free-space.py [w|n] [K]. Needs numpy."""
import numpy as np, sys
Y0, Y1, C0, C1 = 0.282094792, 0.488602512, 0.886226925, 1.02332671
FRONT, SIDE = 0.4006696846, 0.4234313544
def basis(w): return np.array([Y0, -Y1*w[1], Y1*w[2], -Y1*w[0]])
def cosl(n): return np.array([C0, -C1*n[1], C1*n[2], -C1*n[0]])
faces = []
for axis in range(6):
    d = np.zeros(3, int); d[axis >> 1] = 1 if axis % 2 == 0 else -1
    faces.append((d, d.astype(float), d.astype(float), FRONT))
    for face in range(1, 5):
        side = np.zeros(3, int); side[((axis >> 1) + 1 + ((face - 1) >> 1)) % 3] = 1 if face % 2 == 0 else -1
        w = (2 * d + side) / np.sqrt(5)
        faces.append((d, w, side.astype(float), SIDE))
mode = sys.argv[1] if len(sys.argv) > 1 else "w"
K = int(sys.argv[2]) if len(sys.argv) > 2 else 40
N = 2 * K + 21; c = N // 2  # light moves at most one cell per step: it never wraps around
grid = np.zeros((N, N, N, 4))
n_vpl = np.array([0.0, 1.0, 0.0])
grid[c, c, c] = cosl(n_vpl) / np.pi  # flux 1 VPL pointing +y
acc = grid.copy()
cur = grid
for step in range(K):
    # per-cell normaliser
    held = 4*np.pi*Y0*cur[..., 0]
    sent = np.zeros(cur.shape[:3])
    vals = []
    for d, w, nrm, sa in faces:
        v = np.maximum(cur @ basis(w), 0) * sa
        vals.append(v); sent += v
    norm = np.where((held > 0) & (sent > 0), held / np.maximum(sent, 1e-30), 0)
    nxt = np.zeros_like(cur)
    for (d, w, nrm, sa), v in zip(faces, vals):
        lobe = cosl(w if mode == "w" else nrm) / np.pi
        contrib = (v * norm)[..., None] * lobe
        nxt += np.roll(contrib, shift=tuple(d), axis=(0, 1, 2))
    cur = nxt; acc += cur
# irradiance on the plane y = c + R facing down (-y normal), lookup at half a cell below (toward the source)
for R in [2, 3, 6, 10]:
    ys = c + R
    e_lpv = []; e_true = []
    for x in range(c, c + 9, 4):
        p = np.array([x, ys, c], float)
        L = acc[x, ys - 0, c]  # cell at the receiver (centre lookup approx; shift 0.5 cell ignored)
        E = max(0.0, L @ cosl(np.array([0, 1.0, 0])))  # light travelling +y hits a receiver with normal -y: C(-n)=C(+y)
        dvec = p - np.array([c, c, c]); d2 = dvec @ dvec; cos = dvec[1] / np.sqrt(d2)
        Et = (1 / np.pi) * cos * cos / d2
        e_lpv.append(E); e_true.append(Et)
    print(mode, "R", R, "ratio lpv/true", np.round(np.array(e_lpv) / np.array(e_true), 3))
print(mode, "flux in the last step (1 = conserved)", round(4*np.pi*Y0*cur[..., 0].sum(), 6))
