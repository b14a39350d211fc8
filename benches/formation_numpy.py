"""Vectorised NumPy/SciPy RK4 of eq. (4.4) on a sparse neighbour graph.

The researcher's fastest form: a scipy.sparse CSR adjacency (a_ij = 1 iff
j in N_i) and the identity sin(a - b) = sin a cos b - cos a sin b, so every
stage is one np.sin, one np.cos and two sparse mat-vecs.

The improved form (mode `diagonals`, issue 16): the graph's neighbour
offsets j - i grouped, the common ones (a diamond lattice's i - 1, i + 1 and
the front-left fish of each column length) as shifted slices with a 0/1
mask, the rest as a small CSR matrix; sin and cos from one tan(theta/2)
(s = 2t / (1 + t^2), c = (1 - t^2) / (1 + t^2)); every stage in
preallocated buffers, in place.

Mode `diagonals32` (issue 16 round 4) is `diagonals` with every array,
the phases included, in float32: the baseline of the f32 angle-addition
kernel (which keeps its phases in f64, so it is the more accurate of the
two).

NumPy picks its SIMD kernels (np.sin, np.tan, ...) at run time; the
script prints the targets in use ("simd=..."). `NPY_DISABLE_CPU_FEATURES=
"X86_V4 AVX512_ICL"` (NumPy >= 2.4 names) restricts it to AVX2 on an
AVX-512 CPU, as on an AVX2-only machine (benches/formation.rs does so for
its AVX2 comparison).

Usage: formation_numpy.py DIR STEPS_CHECK SECONDS [csr|diagonals|diagonals32]
DIR holds offsets.u32, neighbours.u32, theta0.f64 and params.f64 (omega,
gamma, dt) written by benches/formation.rs. Prints
"osc_steps_per_s=X" (wall clock) and "osc_steps_per_cpu_s=Y" (this
thread's CPU time, robust to other load on the machine) and writes DIR/numpy_final.f64 after STEPS_CHECK steps.
"""

import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp


def diagonal_stepper(offsets, nbrs, n, omega, gamma, dt, dtype=np.float64):
    """The RK4 step of eq. (4.4) with the neighbour sums over shifted slices,
    every array in `dtype` (float64 or float32)."""
    omega, gamma, dt = dtype(omega), dtype(gamma), dtype(dt)
    rows = np.repeat(np.arange(n), np.diff(offsets))
    k = nbrs - rows
    uniq, counts = np.unique(k, return_counts=True)
    common = uniq[counts >= max(1, n // 256)]
    diags = []
    for d in common:
        d = int(d)
        lo, hi = max(0, -d), min(n, n - d)
        mask = np.zeros(n, dtype=dtype)
        mask[rows[k == d]] = 1.0
        diags.append((d, lo, hi, mask[lo:hi].copy()))
    rest = ~np.isin(k, common)
    a_rest = sp.csr_matrix(
        (np.ones(int(rest.sum()), dtype=dtype), (rows[rest], nbrs[rest])),
        shape=(n, n),
    )
    has_rest = a_rest.nnz > 0
    t, t2, den, s, c, acc, tmp, tmp2 = (np.empty(n, dtype=dtype) for _ in range(8))
    ks = [np.empty(n, dtype=dtype) for _ in range(4)]
    stage = np.empty(n, dtype=dtype)
    half, one, two, sixth = dtype(0.5), dtype(1.0), dtype(2.0), dtype(dt / dtype(6.0))

    def f(th: np.ndarray, out: np.ndarray) -> None:
        np.multiply(th, half, out=t)
        np.tan(t, out=t)
        np.multiply(t, t, out=t2)
        np.add(t2, one, out=den)
        np.reciprocal(den, out=den)
        np.multiply(t, den, out=s)
        np.multiply(s, two, out=s)
        np.subtract(one, t2, out=c)
        np.multiply(c, den, out=c)
        acc.fill(0.0)
        for d, lo, hi, mask in diags:
            # sum over j = i + d of sin(theta_i - theta_j), as the CSR form
            a = acc[lo:hi]
            w1, w2 = tmp[lo:hi], tmp2[lo:hi]
            np.multiply(s[lo:hi], c[lo + d:hi + d], out=w1)
            np.multiply(c[lo:hi], s[lo + d:hi + d], out=w2)
            w1 -= w2
            w1 *= mask
            a += w1
        if has_rest:
            np.add(acc, s * (a_rest @ c) - c * (a_rest @ s), out=acc)
        np.multiply(acc, gamma, out=out)
        out += omega

    def step(th: np.ndarray) -> np.ndarray:
        k1, k2, k3, k4 = ks
        f(th, k1)
        np.multiply(k1, half * dt, out=stage)
        np.add(stage, th, out=stage)
        f(stage, k2)
        np.multiply(k2, half * dt, out=stage)
        np.add(stage, th, out=stage)
        f(stage, k3)
        np.multiply(k3, dt, out=stage)
        np.add(stage, th, out=stage)
        f(stage, k4)
        k2 += k3
        k2 *= two
        k1 += k2
        k1 += k4
        k1 *= sixth
        return th + k1

    return step


def simd_targets() -> list[str]:
    """NumPy's dispatched SIMD targets in use on this CPU (after
    NPY_DISABLE_CPU_FEATURES), e.g. ['X86_V3', 'X86_V4', 'AVX512_ICL']."""
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:  # NumPy 1.x
        from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    return [t for t in __cpu_dispatch__ if __cpu_features__.get(t)]


def main() -> None:
    d = Path(sys.argv[1])
    steps_check = int(sys.argv[2])
    seconds = float(sys.argv[3])
    offsets = np.fromfile(d / "offsets.u32", dtype="<u4").astype(np.int64)
    nbrs = np.fromfile(d / "neighbours.u32", dtype="<u4").astype(np.int64)
    theta0 = np.fromfile(d / "theta0.f64", dtype="<f8")
    omega, gamma, dt = np.fromfile(d / "params.f64", dtype="<f8")
    n = theta0.size
    mode = sys.argv[4] if len(sys.argv) > 4 else "csr"
    if mode == "csr":
        a = sp.csr_matrix((np.ones(nbrs.size), nbrs, offsets), shape=(n, n))

        def f(th: np.ndarray) -> np.ndarray:
            s = np.sin(th)
            c = np.cos(th)
            return omega + gamma * (s * (a @ c) - c * (a @ s))

        def step(th: np.ndarray) -> np.ndarray:
            k1 = f(th)
            k2 = f(th + 0.5 * dt * k1)
            k3 = f(th + 0.5 * dt * k2)
            k4 = f(th + dt * k3)
            return th + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    elif mode == "diagonals":
        step = diagonal_stepper(offsets, nbrs, n, omega, gamma, dt)
    elif mode == "diagonals32":
        step = diagonal_stepper(offsets, nbrs, n, omega, gamma, dt, np.float32)
        theta0 = theta0.astype(np.float32)
    else:
        raise SystemExit(f"unknown mode {mode!r}: csr, diagonals or diagonals32")

    th = theta0.copy()
    for _ in range(steps_check):
        th = step(th)
    th.astype("<f8").tofile(d / "numpy_final.f64")

    th = theta0.copy()
    steps = 0
    t0 = time.perf_counter()
    c0 = time.thread_time()
    while True:
        for _ in range(10):
            th = step(th)
        steps += 10
        el = time.perf_counter() - t0
        if el >= seconds:
            break
    cpu = time.thread_time() - c0
    print(f"simd={','.join(simd_targets()) or 'baseline'}")
    print(f"osc_steps_per_s={n * steps / el:.6e}")
    print(f"osc_steps_per_cpu_s={n * steps / cpu:.6e}")


if __name__ == "__main__":
    main()
