"""Fig. 3.4: outputs of the linear CPG when the frequency changes.

R_i = 0.5 rad, X_i = 0, (varphi_12, varphi_13) = (-0.7, -1.6) rad. The thesis
does not print the frequencies; we use nu = 1.0 Hz, then 2.0 Hz from t = 4 s,
then 0.5 Hz from t = 8 s (shoal_cpg::dynamic::Schedule::fig_3_4). The outputs
stay continuous with continuous slope at the switches.

Usage: python fig3_4_frequency_change.py [OUT_DIR] (default python/examples/out)
"""

from __future__ import annotations

import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from shoal import cpg  # noqa: E402

SWITCHES = [(0.0, 1.0), (4.0, 2.0), (8.0, 0.5)]


def main(out_dir: str, duration: float = 12.0, dt: float = 0.001) -> str:
    os.makedirs(out_dir, exist_ok=True)
    sched = [
        dict(t=t, freq=f, amplitudes=[0.5] * 3, biases=[-0.7, -1.6], offsets=[0.0] * 3)
        for t, f in SWITCHES
    ]
    t, theta = cpg.simulate(model="linear", schedule=sched, duration=duration, dt=dt)
    fig, grid = plt.subplots(theta.shape[1], 1, figsize=(8, 6), sharex=True, squeeze=False)
    axes = grid[:, 0]
    for i, ax in enumerate(axes):
        ax.plot(t, theta[:, i], lw=1.0)
        for ts, f in SWITCHES[1:]:
            ax.axvline(ts, color="k", lw=0.8, ls="--")
        ax.set_ylabel(f"theta{i + 1} (rad)")
    for ts, f in SWITCHES:
        axes[0].text(ts + 0.1, 0.58, f"nu = {f} Hz", fontsize=8)
    axes[0].set_ylim(-0.6, 0.75)
    axes[0].set_title("Linear CPG under frequency changes (Fig. 3.4)")
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    path = os.path.join(out_dir, "fig3_4_frequency_change.png")
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


if __name__ == "__main__":
    print(main(sys.argv[1] if len(sys.argv) > 1 else os.path.join("python", "examples", "out")))
