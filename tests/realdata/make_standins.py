"""Build the stand-in still recordings in tests/realdata/ from published Allan curves.

No raw static recording of a real IMU could be found whose licence allows committing it and
whose files are small enough to reach this machine (see docs/realdata-notes.md for the list
searched).  What *is* public under MIT is the set of Allan deviation curves that imu_utils
(gaowenliang/imu_utils, data/) computed from 2-hour still recordings of real sensors.  For each
sensor kept here this script

1. reads that published curve (``<name>/published_curve.csv``, written by
   ``--extract MIRROR`` from the imu_utils git mirror, converted to SI),
2. fits it per channel with a non-negative sum of Allan variances of independent processes
   whose Allan variance is known in closed form: angle quantization (3 Q^2 / tau^2), white
   rate noise (N^2 / tau), a bank of first-order Gauss-Markov processes (correlation times
   log-spaced between 5 samples and the longest published tau) and rate random walk
   (K^2 tau / 3) and a rate ramp (R^2 tau^2 / 2); the fit minimises the relative error of the Allan *variance* on the
   published taus >= ``fit_tau_min``,
3. simulates those processes (exact discretisation, fixed seed), adds a plausible constant
   bias (and gravity on accel_z), rounds to the sensor's output LSB, and
4. writes ``<name>/<name>.parquet`` (columns t, gyro_x..z [rad/s], accel_x..z [m/s^2]).

It does not import imuchar.  Run from the repository root:

    python tests/realdata/make_standins.py --extract /work/.mirror/gaowenliang+imu_utils/repo
    python tests/realdata/make_standins.py            # regenerate the parquet files

The output is bit-for-bit reproducible for a given numpy version (PCG64 streams are stable).
"""

# ruff: noqa: E501  (long source citations and report lines)
from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from scipy.optimize import nnls
from scipy.signal import lfilter

HERE = Path(__file__).resolve().parent
AXES = ("x", "y", "z")
# imu_utils pushes gyro samples as rad/s * 57.3 * 3600 (deg/h with 57.3, not 180/pi)
IMU_UTILS_GYRO_SCALE = 57.3 * 3600.0

SENSORS = {
    "adis16448_standin": dict(
        imu_utils_name="16448",
        fs=200.0,
        duration_s=3600.0,
        gyro_lsb=np.deg2rad(0.04),  # ADIS16448 datasheet: 25 LSB/(deg/s), 0.04 deg/s per LSB
        accel_lsb=0.833e-3 * 9.80665,  # ADIS16448 datasheet: 1200 LSB/g, 0.833 mg per LSB
        gyro_bias=(0.0011, -0.0007, 0.0004),
        accel_bias=(0.031, -0.052, 9.80665 + 0.018),
        fit_tau_min=0.02,
        seed=16448,
    ),
    "bmi160_standin": dict(
        imu_utils_name="BMI160",
        fs=200.0,
        duration_s=2700.0,
        gyro_lsb=np.deg2rad(1.0 / 16.4),  # BMI160 datasheet: +-2000 deg/s range, 16.4 LSB/(deg/s)
        accel_lsb=9.80665 / 2048.0,  # BMI160 datasheet: +-16 g range, 2048 LSB/g
        gyro_bias=(0.0042, -0.0031, 0.0015),
        accel_bias=(0.12, -0.08, 9.80665 + 0.21),
        fit_tau_min=0.02,
        seed=160,
    ),
    "gx4_standin": dict(
        imu_utils_name="gx4",
        fs=500.0,
        duration_s=1800.0,
        # the 3DM-GX4 outputs IEEE floats; the grid below only keeps the file small: it is
        # about 1/4 of the per-sample white-noise sigma (its own noise adds < 0.7 % in variance)
        gyro_lsb=3.0e-4,
        accel_lsb=4.0e-3,
        gyro_bias=(0.0006, 0.0009, -0.0004),
        accel_bias=(-0.021, 0.013, 9.80665 - 0.009),
        fit_tau_min=0.008,
        seed=4,
    ),
}


def extract(mirror: Path) -> None:
    """Write <name>/published_curve.csv from the imu_utils git mirror (bare repository)."""
    commit = subprocess.check_output(
        ["git", "--git-dir", str(mirror), "rev-parse", "HEAD"], text=True
    ).strip()

    def load(name: str) -> np.ndarray:
        out = subprocess.check_output(
            ["git", "--git-dir", str(mirror), "show", f"{commit}:data/{name}"]
        )
        return np.array(out.split(), dtype=float)

    for folder, cfg in SENSORS.items():
        s = cfg["imu_utils_name"]
        tau_g = load(f"data_{s}_gyr_t.txt")
        tau_a = load(f"data_{s}_acc_t.txt")
        if not np.allclose(tau_g, tau_a):
            raise SystemExit(f"{s}: gyro and accel taus differ")
        cols = {"tau_s": tau_g}
        for ax in AXES:
            cols[f"gyro_{ax}"] = load(f"data_{s}_gyr_{ax}.txt") / IMU_UTILS_GYRO_SCALE
        for ax in AXES:
            cols[f"accel_{ax}"] = load(f"data_{s}_acc_{ax}.txt")
        d = HERE / folder
        d.mkdir(exist_ok=True)
        with open(d / "published_curve.csv", "w") as f:
            f.write(
                f"# Allan deviation published by gaowenliang/imu_utils (MIT, Copyright (c) 2018 gaowenliang),\n"
                f"# commit {commit}, files data/data_{s}_{{gyr,acc}}_{{t,x,y,z}}.txt;\n"
                f"# gyro converted from deg/h (imu_utils scale 57.3*3600 per rad/s) to rad/s, accel in m/s^2\n"
            )
            f.write(",".join(cols) + "\n")
            for i in range(len(tau_g)):
                f.write(",".join(repr(float(cols[c][i])) for c in cols) + "\n")
        print("wrote", d / "published_curve.csv")


def read_curve(folder: str) -> dict[str, np.ndarray]:
    path = HERE / folder / "published_curve.csv"
    lines = [ln for ln in path.read_text().splitlines() if not ln.startswith("#")]
    names = lines[0].split(",")
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    return {n: data[:, i] for i, n in enumerate(names)}


def gm_avar(tau: np.ndarray, T: float) -> np.ndarray:
    """Allan variance of a first-order Gauss-Markov process of unit variance, time constant T."""
    x = tau / T
    with np.errstate(over="ignore"):
        inner = 1.0 - (3.0 - 4.0 * np.exp(-x) + np.exp(-2.0 * x)) / (2.0 * x)
    small = x < 1e-3
    inner[small] = x[small] ** 2 / 3.0 - x[small] ** 3 / 4.0
    return 2.0 * T / tau * inner


def fit_channel(tau: np.ndarray, adev: np.ndarray, dt: float, tau_min: float) -> dict:
    keep = tau >= tau_min
    tau_k, avar_k = tau[keep], adev[keep] ** 2
    Ts = np.logspace(np.log10(5 * dt), np.log10(tau.max()), 14)
    basis = [3.0 / tau_k**2, 1.0 / tau_k, tau_k / 3.0, tau_k**2 / 2.0] + [
        gm_avar(tau_k, T) for T in Ts
    ]
    A = np.stack(basis, axis=1) / avar_k[:, None]
    w, _ = nnls(A, np.ones_like(avar_k))
    model = np.stack(basis, axis=1) @ w
    return dict(
        Q=float(np.sqrt(w[0])),
        N=float(np.sqrt(w[1])),
        K=float(np.sqrt(w[2])),
        R=float(np.sqrt(w[3])),
        gm=[(float(T), float(np.sqrt(v))) for T, v in zip(Ts, w[4:], strict=True) if v > 0],
        max_rel_err_adev=float(np.max(np.abs(np.sqrt(model / avar_k) - 1.0))),
    )


def simulate(p: dict, fs: float, n: int, rng: np.random.Generator) -> np.ndarray:
    dt = 1.0 / fs
    y = np.zeros(n)
    if p["Q"] > 0:  # white noise of std Q on the angle, differentiated: avar = 3 Q^2 / tau^2
        e = rng.standard_normal(n + 1) * p["Q"]
        y += np.diff(e) / dt
    y += rng.standard_normal(n) * p["N"] / np.sqrt(dt)
    if p["K"] > 0:
        y += np.cumsum(rng.standard_normal(n) * p["K"] * np.sqrt(dt))
    if p["R"] > 0:  # rate ramp (a slow drift, e.g. warming): avar = R^2 tau^2 / 2
        y += (1.0 if rng.random() < 0.5 else -1.0) * p["R"] * np.arange(n) * dt
    for T, sigma in p["gm"]:
        phi = np.exp(-dt / T)
        w = rng.standard_normal(n) * sigma * np.sqrt(1.0 - phi * phi)
        x0 = rng.standard_normal() * sigma
        x, _ = lfilter([1.0], [1.0, -phi], w, zi=[phi * x0])
        y += x
    return y


def build(folder: str, cfg: dict) -> None:
    curve = read_curve(folder)
    fs = cfg["fs"]
    n = round(cfg["duration_s"] * fs)
    rng = np.random.Generator(np.random.PCG64(cfg["seed"]))
    t = np.arange(n, dtype=np.float64) / fs
    cols: dict[str, np.ndarray] = {"t": t}
    fits = {}
    for kind, lsb, bias in (
        ("gyro", cfg["gyro_lsb"], cfg["gyro_bias"]),
        ("accel", cfg["accel_lsb"], cfg["accel_bias"]),
    ):
        for i, ax in enumerate(AXES):
            ch = f"{kind}_{ax}"
            p = fit_channel(curve["tau_s"], curve[ch], 1.0 / fs, cfg["fit_tau_min"])
            fits[ch] = p
            y = bias[i] + simulate(p, fs, n, rng)
            cols[ch] = np.round(y / lsb) * lsb
    table = pa.table(cols)
    out = HERE / folder / f"{folder}.parquet"
    pq.write_table(
        table,
        out,
        compression="zstd",
        compression_level=19,
        use_dictionary=[c for c in cols if c != "t"],
        column_encoding={"t": "BYTE_STREAM_SPLIT"},
    )
    meta = dict(
        generator="tests/realdata/make_standins.py",
        numpy=np.__version__,
        fs_hz=fs,
        samples=n,
        duration_s=n / fs,
        seed=cfg["seed"],
        gyro_lsb_rad_s=cfg["gyro_lsb"],
        accel_lsb_m_s2=cfg["accel_lsb"],
        fit_tau_min_s=cfg["fit_tau_min"],
        fitted_processes=fits,
    )
    (HERE / folder / "standin_model.json").write_text(json.dumps(meta, indent=2) + "\n")
    print(f"wrote {out} ({out.stat().st_size / 1e6:.2f} MB)")
    for ch, p in fits.items():
        print(
            f"  {ch}: N={p['N']:.3g} K={p['K']:.3g} R={p['R']:.3g} Q={p['Q']:.3g} GM={len(p['gm'])} fit max rel err {p['max_rel_err_adev']:.3f}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--extract",
        type=Path,
        help="imu_utils bare git mirror: (re)write published_curve.csv first",
    )
    ap.add_argument("--only", help="build only this folder")
    args = ap.parse_args()
    if args.extract:
        extract(args.extract)
    for folder, cfg in SENSORS.items():
        if args.only and folder != args.only:
            continue
        build(folder, cfg)


if __name__ == "__main__":
    main()
