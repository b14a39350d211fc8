"""Calibration curves of the simulated fish beside the thesis's values.

Speed vs frequency (Fig. 3.2b: rising to 38.2 cm/s at 2.5 Hz, falling beyond)
and turning radius vs offset at nu = 1 Hz (Fig. 3.7a: 13.34 cm at |X| = 1 rad).

Usage: python sim_calibration.py [OUT_DIR] [--quick]
"""

from __future__ import annotations

import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from shoal import sim  # noqa: E402

THESIS_PEAK = (2.5, 38.2)  # section 3.2
THESIS_RADIUS = (1.0, 13.34)  # section 3.3.3


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    quick = "--quick" in sys.argv
    out = args[0] if args else os.path.join(os.path.dirname(__file__), "out")
    os.makedirs(out, exist_ok=True)
    if quick:
        freqs = np.array([1.0, 2.5, 3.0])
        offsets = np.array([-1.0, 0.5, 1.0])
        sd, ss, td, ts = 6.0, 3.0, 12.0, 5.0
    else:
        freqs = np.arange(0.5, 3.01, 0.25)
        offsets = np.array([-1.0, -0.75, -0.5, -0.25, 0.25, 0.5, 0.75, 1.0])
        sd, ss, td, ts = 12.0, 6.0, 25.0, 10.0
    speeds = np.array([sim.measure(f, 0.0, sd, ss)["speed_cm_s"] for f in freqs])
    radii = np.array([sim.measure(1.0, x, td, ts)["radius_cm"] for x in offsets])
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].plot(freqs, speeds, "o-", label="shoal-sim2d (default: simulator-tuned table)")
    ax[0].plot(*THESIS_PEAK, "r*", ms=14, label="thesis: 38.2 cm/s at 2.5 Hz")
    ax[0].axhspan(38.2 * 0.85, 38.2 * 1.15, color="r", alpha=0.1, label="+-15 %")
    ax[0].set_xlabel("frequency nu (Hz)")
    ax[0].set_ylabel("forward speed (cm/s)")
    ax[0].set_title("Speed vs frequency (Fig. 3.2b)")
    ax[0].legend(fontsize=8)
    ax[1].plot(offsets, radii, "o-", label="shoal-sim2d, nu = 1 Hz")
    ax[1].plot([-1.0, 1.0], [13.34, 13.34], "r*", ms=14, label="thesis: 13.34 cm at |X| = 1")
    ax[1].axhspan(13.34 * 0.75, 13.34 * 1.25, color="r", alpha=0.1, label="+-25 %")
    ax[1].set_xlabel("offset X (rad; > 0 turns right)")
    ax[1].set_ylabel("turning radius (cm)")
    ax[1].set_title("Radius vs offset (Fig. 3.7a)")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    path = os.path.join(out, "sim_calibration.png")
    fig.savefig(path, dpi=110)
    with open(os.path.join(out, "sim_calibration.csv"), "w", encoding="utf-8") as f:
        f.write("quantity,x,value\n")
        for x, v in zip(freqs, speeds):
            f.write(f"speed_cm_s,{x:.2f},{v:.2f}\n")
        for x, v in zip(offsets, radii):
            f.write(f"radius_cm,{x:.2f},{v:.2f}\n")
    print(path)


if __name__ == "__main__":
    main()
