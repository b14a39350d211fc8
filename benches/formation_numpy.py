"""Vectorised NumPy/SciPy RK4 of eq. (4.4) on a sparse neighbour graph.

The researcher's fastest form: a scipy.sparse CSR adjacency (a_ij = 1 iff
j in N_i) and the identity sin(a - b) = sin a cos b - cos a sin b, so every
stage is one np.sin, one np.cos and two sparse mat-vecs.

Usage: formation_numpy.py DIR STEPS_CHECK SECONDS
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


def main() -> None:
    d = Path(sys.argv[1])
    steps_check = int(sys.argv[2])
    seconds = float(sys.argv[3])
    offsets = np.fromfile(d / "offsets.u32", dtype="<u4").astype(np.int64)
    nbrs = np.fromfile(d / "neighbours.u32", dtype="<u4").astype(np.int64)
    theta0 = np.fromfile(d / "theta0.f64", dtype="<f8")
    omega, gamma, dt = np.fromfile(d / "params.f64", dtype="<f8")
    n = theta0.size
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
    print(f"osc_steps_per_s={n * steps / el:.6e}")
    print(f"osc_steps_per_cpu_s={n * steps / cpu:.6e}")


if __name__ == "__main__":
    main()
