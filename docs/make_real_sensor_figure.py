"""docs/real_sensor_adis16448.png: the fit on a real ADIS16448's curve, all taus and the range.

Run from the repository's top: ``python docs/make_real_sensor_figure.py``.  The curve is
imu_utils' (gaowenliang/imu_utils, MIT), a two-hour still recording of an ADIS16448, in
tests/realdata/adis16448_standin/published_curve.csv.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from imuchar.fit import fit_noise
from imuchar.units import DEG, HOUR
from tests.realdata.test_published_curves import _curve

curve = _curve("adis16448", "gyro_x")
# What imuchar 0.1.0.dev0 at commit be3c336 (before the fit range) fitted on this curve:
# N = 1.45e-4 rad/sqrt(s), B = 2.62e-4 rad/s, nothing else (its fit_noise on the same curve).
BEFORE = {"Q": 0.0, "N": 1.45e-4, "B": 2.62e-4, "K": 0.0, "R": 0.0}
scale = HOUR / DEG
fig = Figure(figsize=(11.0, 4.6), layout="constrained")
for ax, (title, fit_taus) in zip(
    fig.subplots(1, 2, sharey=True),
    [
        ("before (be3c336): every tau, weighted by its EDF", "before"),
        ("now: the fit range leaves the filter out", None),
    ],
    strict=True,
):
    fit = fit_noise(curve)
    if fit_taus == "before":
        from dataclasses import replace

        from imuchar.fit import NoiseTerm

        terms = {k: NoiseTerm(k, v or None, 0.0) for k, v in BEFORE.items()}
        fit = replace(fit, terms=terms, fit_range=None, goodness=None)
    span = np.geomspace(curve.tau_s[0], curve.tau_s[-1], 300)
    ax.fill_between(curve.tau_s, curve.lower * scale, curve.upper * scale, color="tab:red",
                    alpha=0.2, lw=0)  # fmt: skip
    ax.loglog(curve.tau_s, curve.deviation * scale, "o", ms=2.5, color="tab:red",
              label="ADIS16448 gyro_x (imu_utils)")  # fmt: skip
    ax.loglog(span, fit.model(span) * scale, color="k", lw=1.5, label="fitted model (sum)")
    for term, style in (("N", "--"), ("B", "-."), ("K", ":")):
        if fit[term].resolved:
            ax.loglog(span, fit.line(term, span) * scale, "k", lw=0.8, ls=style,
                      label=f"{term} = {fit[term].value * (scale if term != 'N' else 60 / DEG):.3g}"
                      + (" deg/sqrt(h)" if term == "N" else " deg/h" if term == "B"
                         else " deg/h/sqrt(h)"))  # fmt: skip
    r = fit.fit_range
    if r is not None and r.band_limit_tau_s is not None:
        ax.axvspan(curve.tau_s[0] / 1.1, r.tau_min_s / 1.1, color="0.5", alpha=0.15,
                   label="left out (the sensor's filter)")  # fmt: skip
    if fit.floor is not None:
        ax.plot(fit.floor_tau_s, fit.floor * scale, "v", color="k", label="Allan floor")
    g = fit.goodness
    mid = (curve.tau_s >= 1.0) & (curve.tau_s <= curve.duration_s / 20)
    ratio = fit.model(curve.tau_s[mid]) / curve.deviation[mid]
    worst = float(np.max(np.maximum(ratio, 1 / ratio)))
    ax.set_title(f"{title}\nmodel within {worst:.2g}x of the curve from 1 s to T/20"
                 + (f", chi2/dof {g.reduced:.2g}" if g else ""), fontsize=10)  # fmt: skip
    ax.set_ylim(curve.deviation.min() * scale / 3, curve.deviation.max() * scale * 3)
    ax.set_xlabel("tau (s)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
fig.axes[0].set_ylabel("overlapping Allan deviation (deg/h)")
fig.savefig(Path(__file__).with_name("real_sensor_adis16448.png"), dpi=110)
