"""Fig. 3.5: a sequence of locomotion behaviours through the transition layer.

Fast forward (0-4 s), slow forward (4-8 s), gentle left turn (8-12 s), sharp
right turn (12-16 s). The thesis does not print the commands; we use
(nu, X) = (2.5 Hz, 0), (1.0 Hz, 0), (1.0 Hz, -0.3 rad), (1.0 Hz, +0.8 rad)
(shoal.cpg.fig35_commands()); the transition layer turns them into
(nu, R_i, X_i, varphi_1j) with the shipped speed table.

Usage: python fig3_5_behaviour_sequence.py [OUT_DIR] (default python/examples/out)
"""

from __future__ import annotations

import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from shoal import cpg  # noqa: E402


def main(out_dir: str, duration: float = 16.0, dt: float = 0.001) -> str:
    os.makedirs(out_dir, exist_ok=True)
    sched = cpg.fig35_schedule()
    t, theta = cpg.simulate(model="linear", schedule=sched, duration=duration, dt=dt)
    fig, grid = plt.subplots(theta.shape[1], 1, figsize=(9, 6), sharex=True, squeeze=False)
    axes = grid[:, 0]
    for i, ax in enumerate(axes):
        ax.plot(t, theta[:, i], lw=0.9)
        for ts, *_ in cpg.fig35_commands()[1:]:
            ax.axvline(ts, color="k", lw=0.8, ls="--")
        ax.set_ylabel(f"theta{i + 1} (rad)")
    for ts, nu, x, name in cpg.fig35_commands():
        axes[0].text(ts + 0.1, 1.05, f"{name}\nnu={nu} Hz, X={x:+.1f}", fontsize=7, va="bottom")
    axes[0].set_ylim(-1.2, 1.6)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Behaviour sequence through the transition layer (Fig. 3.5)")
    fig.tight_layout()
    path = os.path.join(out_dir, "fig3_5_behaviour_sequence.png")
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


if __name__ == "__main__":
    print(main(sys.argv[1] if len(sys.argv) > 1 else os.path.join("python", "examples", "out")))
