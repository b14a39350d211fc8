"""Fig. 5.3: the Fermi process with co-evolving k against the learning coefficient eta.

Usage: python fig5_3_fermi.py [OUT_DIR] [--runs R] [--etas 1.0,1.5] [--fixed-games G]

N = 12, beta = 2, k(0) = 0.5, k in [0.1, 1.5], equal initial shares, eta from
1.0 to 3.0 in steps of 0.05, 10^4 runs per eta (the thesis's setting). A run
lasts until the population is absorbed (then k goes to its limit); with
--fixed-games it lasts exactly G stage games instead (see docs/games-ch5.md).
(a) mean final share of ALLC, TFT, STFT; (b) epsilon_k, the fraction of
runs ending at k = k_min. Also writes the numbers as CSV.
"""

from __future__ import annotations

import argparse
import os
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from shoal import games  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("out", nargs="?", default=os.path.join("python", "examples", "out"))
    ap.add_argument("--runs", type=int, default=10_000)
    ap.add_argument("--etas", default=None)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--fixed-games", type=int, default=None)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    etas = None if args.etas is None else [float(v) for v in args.etas.split(",")]
    t0 = time.time()
    r = games.fermi_sweep(etas, runs=args.runs, seed=args.seed, fixed_games=args.fixed_games)
    secs = time.time() - t0
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    for i, name in enumerate(["ALLC", "TFT", "STFT"]):
        a1.plot(r.eta, r.shares[:, i], "o-", ms=3, label=name)
    a1.plot(r.eta, r.shares[:, 0] + r.shares[:, 1], "k:", lw=1, label="ALLC + TFT")
    a1.set_xlabel("learning coefficient $\\eta$")
    a1.set_ylabel("population share")
    a1.set_title("(a) final population distribution")
    a1.legend()
    a2.plot(r.eta, r.eps_k, "o-", ms=3, color="C3")
    a2.set_xlabel("learning coefficient $\\eta$")
    a2.set_ylabel("$\\epsilon_k$")
    a2.set_ylim(-0.02, 1.02)
    a2.set_title("(b) fraction of runs with k -> k_min")
    mode = "until absorption" if args.fixed_games is None else f"{args.fixed_games} stage games"
    fig.suptitle(f"Fig. 5.3: Fermi process, {args.runs} runs per eta, runs last {mode}")
    fig.tight_layout()
    suffix = "" if args.fixed_games is None else f"_fixed{args.fixed_games}"
    path = os.path.join(args.out, f"fig5_3_fermi{suffix}.png")
    fig.savefig(path, dpi=120)
    csv = os.path.join(args.out, f"fig5_3_fermi{suffix}.csv")
    data = np.column_stack([r.eta, r.shares, r.eps_k, r.frac_k_max, r.mean_k, r.mean_games])
    np.savetxt(
        csv,
        data,
        delimiter=",",
        header="eta,ALLC,TFT,STFT,eps_k,frac_k_max,mean_k,mean_games",
        comments="",
    )
    print(path)
    print(f"{r.stage_games} stage games in {secs:.2f} s")


if __name__ == "__main__":
    main()
