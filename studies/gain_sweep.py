"""Study: station attitude-loop rate gain vs pointing error and array root moment (one vmapped run).

Usage: python studies/gain_sweep.py [--case phase1-baseline] [--t-end 60] [--n 12]
Writes studies/out/gain_sweep.png and studies/out/gain_sweep.json. Uses only the public API.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import stariss_jax  # noqa: F401
from stariss_jax.analysis import sweep
from stariss_jax.sim.case import load_case
from stariss_jax.outputs import write_json_atomic


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--case", default="phase1-baseline")
    ap.add_argument("--t-end", type=float, default=60.0)
    ap.add_argument("--n", type=int, default=12)
    ap.add_argument("--out", default=str(Path(__file__).parent / "out"))
    a = ap.parse_args(argv)
    case = load_case(a.case)
    config = case.config.replace(t_end=a.t_end)
    values = np.geomspace(0.5, 8.0, a.n)
    res = sweep(case.params, config, "acs.k_rate", values)
    pe = np.asarray(res["rms_pointing_error_deg"])
    rm = np.asarray(res["max_root_moment_Nm"])
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    fig, ax1 = plt.subplots(figsize=(7, 4))
    ax1.semilogx(values, pe, "o-", color="C0")
    ax1.set_xlabel("acs.k_rate [1/s]")
    ax1.set_ylabel("RMS pointing error [deg]", color="C0")
    ax2 = ax1.twinx()
    ax2.semilogx(values, rm, "s--", color="C1")
    ax2.set_ylabel("peak root moment [N m]", color="C1")
    ax1.set_title(f"{a.case}: rate-gain sweep over {a.t_end:g} s")
    fig.tight_layout()
    fig.savefig(out / "gain_sweep.png", dpi=110)
    write_json_atomic(out / "gain_sweep.json", {"case": a.case, "t_end_s": a.t_end, "acs.k_rate": values,
                                                "rms_pointing_error_deg": pe, "max_root_moment_Nm": rm,
                                                "ok": np.asarray(res["ok"])})
    print(f"wrote {out / 'gain_sweep.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
