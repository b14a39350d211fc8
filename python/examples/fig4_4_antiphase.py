"""Fig. 4.4: phases and neighbour phase differences of the 14-fish formation.

Usage: python fig4_4_antiphase.py [OUT_DIR] [--t-end T] [--seed S]
(default OUT_DIR python/examples/out). The formation 2-3-4-3-2 of Fig. 4.3
starts from random phases in [0, 2 pi) (seed S) and runs eq. (4.5) with RK4;
the upper panel shows the phases without the shared omega t term, the lower
panel (theta_i - theta_j) mod 2 pi for every neighbour pair: all reach pi.
Writes fig4_4_antiphase.png and prints the sync time and the final error.
"""

from __future__ import annotations

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from shoal import formation  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("out", nargs="?", default=os.path.join("python", "examples", "out"))
    ap.add_argument("--t-end", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    f = formation.diamond([2, 3, 4, 3, 2])
    sim = formation.simulate(f, seed=args.seed, t_end=args.t_end, sample_interval=0.05)
    i, j, d = sim.differences()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for k in range(sim.phases.shape[1]):
        a1.plot(sim.times, sim.phases[:, k], lw=1, label=f"{k + 1}")
    a1.set_ylabel(r"$\theta_i$ (rad)")
    a1.set_title("Fig. 4.4: 14 fish in the formation 2-3-4-3-2 (eq. 4.5)")
    a1.legend(ncol=7, fontsize=7, loc="upper right")
    for e in range(d.shape[1]):
        a2.plot(sim.times, d[:, e], lw=0.8)
    a2.axhline(np.pi, color="k", ls="--", lw=0.8)
    a2.set_ylabel(r"$(\theta_i - \theta_j)\ \mathrm{mod}\ 2\pi$, $j \in N_i$")
    a2.set_xlabel("t (s)")
    a2.set_ylim(0, 2 * np.pi)
    fig.tight_layout()
    path = os.path.join(args.out, "fig4_4_antiphase.png")
    fig.savefig(path, dpi=120)
    print(f"sync time (1e-3): {sim.sync_time(1e-3)}  final max |dtheta - pi|: {sim.final_error:.3e}")
    print(path)


if __name__ == "__main__":
    main()
