"""Regenerate docs/images/paper_body_acceleration.png, the README's figure.

The paper's section 4.1 set-up (``ps.paper_scenario``) driven by the passive suspension
and by the proposed controller: the body (sprung-mass) acceleration over the 10 s run,
with the RMS of each (whole run, and from 2 s) in the legend.

    .venv/bin/python scripts/readme_figure.py [OUT.png]
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import pneumatic_suspension as ps  # noqa: E402

DEFAULT_OUT = (
    Path(__file__).resolve().parents[1] / "docs" / "images" / "paper_body_acceleration.png"
)
LABELS = {"passive": "passive", "proposed": "proposed (ESO + RBF network + PPF)"}


def main(out: Path = DEFAULT_OUT) -> Path:
    fig, ax = plt.subplots(figsize=(8.0, 2.8), constrained_layout=True)
    for name, style in (("passive", {"color": "0.55", "lw": 0.9}), ("proposed", {"lw": 0.9})):
        r = ps.simulate(ps.paper_scenario(name))
        full, steady = r.metrics("full")["rms_acc"], r.metrics("steady")["rms_acc"]
        label = f"{LABELS[name]}: RMS {full:.2f} m/s$^2$ (whole run), {steady:.3f} (from 2 s)"
        ax.plot(r.t, r["z_s_ddot"], label=label, **style)
    ax.set_xlim(0.0, 10.0)
    ax.set_ylim(-4.0, 4.0)  # the proposed controller's first 0.2 s peak is clipped
    ax.set_xlabel("t [s]")
    ax.set_ylabel("body acceleration [m/s$^2$]")
    ax.set_title(
        "Paper set-up (section 4.1): 2 cm, 2 Hz road, 5 cm initial offset, 550 $\\pm$ 100 kg"
    )
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize="small")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


if __name__ == "__main__":
    print(f"wrote {main(Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_OUT)}")
