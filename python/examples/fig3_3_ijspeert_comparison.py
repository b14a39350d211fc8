"""Fig. 3.3: the linear CPG vs Ijspeert's CPG when the phase biases switch.

nu = 1 Hz (omega = 2 pi rad/s), R_i = 0.5 rad, X_i = 0; the biases
(varphi_12, varphi_13) switch from (-0.7, -1.6) to (1.2, 0.7) rad at t = 3 s
(linear CPG) and t = 2.92 s (Ijspeert's, a_r = a_x = 20, w_ij = 5).

Usage: python fig3_3_ijspeert_comparison.py [OUT_DIR] (default python/examples/out)
"""

from __future__ import annotations

import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from shoal import cpg  # noqa: E402


def schedule(switch: float) -> list:
    common = dict(freq=1.0, amplitudes=[0.5] * 3, offsets=[0.0] * 3)
    return [dict(t=0.0, biases=[-0.7, -1.6], **common), dict(t=switch, biases=[1.2, 0.7], **common)]


def main(out_dir: str, duration: float = 6.0, dt: float = 0.001) -> str:
    os.makedirs(out_dir, exist_ok=True)
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for ax, (model, switch, title) in zip(
        axes,
        [
            ("linear", 3.0, "(a) linear CPG, biases switch at t = 3 s"),
            ("ijspeert", 2.92, "(b) Ijspeert's CPG, biases switch at t = 2.92 s"),
        ],
    ):
        t, theta = cpg.simulate(model=model, schedule=schedule(switch), duration=duration, dt=dt)
        for i in range(theta.shape[1]):
            ax.plot(t, theta[:, i], label=f"theta{i + 1}")
        ax.axvline(switch, color="k", lw=0.8, ls="--")
        ax.set_title(title)
        ax.set_ylabel("theta (rad)")
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    path = os.path.join(out_dir, "fig3_3_ijspeert_comparison.png")
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


if __name__ == "__main__":
    print(main(sys.argv[1] if len(sys.argv) > 1 else os.path.join("python", "examples", "out")))
