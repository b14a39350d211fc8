"""The simulated formation of section 4.3: a [2, 3, 2] diamond swimming in
the tank with CPGs coupled by the antiphase law through the simulated radio.

Left: the neighbour pairs' first-joint phase differences (mod 2 pi) vs time,
converging to pi (the dashed line) after the coupling starts (dotted), with
16-bit and 4-bit phases. Right: the max antiphase error (log scale) for
16, 6 and 4 bits and without coupling, beside shoal-formation's coupled-CPG
model (exact phases, no radio).

Usage: python sim_formation.py [OUT_DIR] [--quick]
"""

from __future__ import annotations

import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from shoal import sim  # noqa: E402


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    quick = "--quick" in sys.argv
    out = args[0] if args else os.path.join(os.path.dirname(__file__), "out")
    os.makedirs(out, exist_ok=True)
    duration = 8.0 if quick else 30.0
    dt = 0.002 if quick else 0.001
    runs = {}
    for label, kw in [("16 bits", dict(bits=16)), ("6 bits", dict(bits=6)),
                      ("4 bits", dict(bits=4)), ("uncoupled", dict(coupling=False))]:
        runs[label] = sim.run(sim.formation(duration=duration, dt=dt, **kw))  # type: ignore[arg-type]
    ref = runs["16 bits"]
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    for e in range(ref.pairs.shape[0]):
        i, j = ref.pairs[e]
        ax[0].plot(ref.t, ref.phase_differences[:, e], lw=1, label=f"{i + 1}-{j + 1}")
    ax[0].axhline(np.pi, ls="--", color="k", lw=0.8)
    ax[0].axvline(2.0, ls=":", color="grey")
    ax[0].set_xlabel("t (s)")
    ax[0].set_ylabel(r"$(\phi_{i1} - \phi_{j1})$ mod $2\pi$ (rad)")
    ax[0].set_title("neighbour pairs, 16-bit phases")
    ax[0].legend(fontsize=7, ncol=2)
    for label, r in runs.items():
        ax[1].semilogy(r.t, np.maximum(r.antiphase_error, 1e-5), label=label)
    s = ref.summary
    if s.get("model_sync_time") is not None:
        ax[1].axvline(s["model_sync_time"], ls="--", color="k", lw=0.8,
                      label="model sync time")
    ax[1].axhline(s["tolerance"], ls=":", color="grey")
    ax[1].set_xlabel("t (s)")
    ax[1].set_ylabel("max antiphase error (rad)")
    ax[1].set_title("max over neighbour pairs")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    path = os.path.join(out, "sim_formation.png")
    fig.savefig(path, dpi=110)
    for label, r in runs.items():
        print(f"{label}: final error {r.summary['max_antiphase_error']:.4f} rad, "
              f"sync time {r.summary['sync_time']}")
    print(path)


if __name__ == "__main__":
    main()
