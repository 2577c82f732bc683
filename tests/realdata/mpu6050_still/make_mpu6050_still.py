"""Convert the MIT-licensed MPU-6050 still recording to Parquet and compute its references.

Source: github.com/tomisuarez2/ImuCalibration, commit c86ea2531da0da7929b884b52d8955c0ea0615ff,
file "calibration data/example_data_tinit_calc.csv" (5 header rows, then raw int16 LSB
ax,ay,az,gx,gy,gz at Fs = 100 Hz, no time stamps).  See SOURCE.md.

    python make_mpu6050_still.py SOURCE_CSV      # writes mpu6050_still.parquet and reference.json

Does not import imuchar.  Values are the raw integers times a constant (no filtering, no
resampling); t = i / 100 s.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import allantools
import numpy as np
import pandas as pd
import scipy
import scipy.signal

HERE = Path(__file__).resolve().parent
FS = 100.0
GYRO_LSB = np.pi / 180.0 / 131.0  # +-250 deg/s range (MPU6050::initialize default)
ACCEL_LSB = 9.80665 / 16384.0  # +-2 g range (MPU6050::initialize default)
CHANNELS = ["gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"]


def read_source(path: Path) -> tuple[float, np.ndarray]:
    lines = path.read_text().splitlines()
    assert lines[0].split(",")[0] == "Fs" and float(lines[0].split(",")[1]) == FS
    assert lines[4].replace(" ", "") == "ax,ay,az,gx,gy,gz"
    raw = np.loadtxt(lines[5:], delimiter=",")
    assert np.all(raw == np.round(raw)) and np.abs(raw).max() < 32768
    return FS, raw.astype(np.int64)


def to_frame(raw: np.ndarray) -> pd.DataFrame:
    n = raw.shape[0]
    frame = {"t": np.arange(n, dtype=np.float64) / FS}
    for i, axis in enumerate("xyz"):
        frame[f"gyro_{axis}"] = raw[:, 3 + i].astype(np.float64) * GYRO_LSB
    for i, axis in enumerate("xyz"):
        frame[f"accel_{axis}"] = raw[:, i].astype(np.float64) * ACCEL_LSB
    return pd.DataFrame(frame)


def line_read(taus: np.ndarray, adev: np.ndarray) -> dict:
    """N from the -1/2 line: the longest run of octave taus whose local slope is -0.5 +- 0.05,
    spanning at least half a decade; N = mean(adev * sqrt(tau)) over that run. Else null."""
    slope = np.diff(np.log10(adev)) / np.diff(np.log10(taus))
    ok = np.abs(slope + 0.5) <= 0.05
    best = None
    i = 0
    while i < len(ok):
        if ok[i]:
            j = i
            while j + 1 < len(ok) and ok[j + 1]:
                j += 1
            span = (i, j + 1)  # tau indices i .. j+1
            if best is None or (span[1] - span[0]) > (best[1] - best[0]):
                best = span
            i = j + 1
        else:
            i += 1
    if best is None or np.log10(taus[best[1]] / taus[best[0]]) < 0.5:
        return {
            "N": None,
            "tau_range_s": None,
            "note": "no run of octave taus with slope -0.5 +- 0.05 over half a decade",
        }
    sel = slice(best[0], best[1] + 1)
    return {
        "N": float(np.mean(adev[sel] * np.sqrt(taus[sel]))),
        "tau_range_s": [float(taus[best[0]]), float(taus[best[1]])],
        "slopes": [round(float(s), 4) for s in slope[best[0] : best[1]]],
    }


def psd_white(x: np.ndarray, band: tuple[float, float]) -> dict:
    f, s1 = scipy.signal.welch(x - x.mean(), fs=FS, nperseg=4096, detrend="constant")  # one-sided
    sel = (f >= band[0]) & (f <= band[1])
    level = float(np.median(s1[sel]))
    # flatness: ratio of the band's upper-half mean to its lower-half mean
    mid = np.sqrt(band[0] * band[1])
    lo = s1[sel & (f < mid)].mean()
    hi = s1[sel & (f >= mid)].mean()
    return {
        "N_psd": float(np.sqrt(level / 2.0)),
        "band_hz": list(band),
        "S1_median": level,
        "upper_over_lower_half": float(hi / lo),
        "welch": "scipy.signal.welch, nperseg 4096, Hann, one-sided S1; N = sqrt(median S1 / 2)",
    }


def references(df: pd.DataFrame) -> dict:
    n = len(df)
    duration = n / FS
    out = {
        "generator": "tests/realdata/mpu6050_still/make_mpu6050_still.py (no imuchar import)",
        "versions": {
            "allantools": allantools.__version__,
            "numpy": np.__version__,
            "scipy": scipy.__version__,
        },
        "file": "mpu6050_still.parquet",
        "fs_hz": FS,
        "samples": n,
        "duration_s": duration,
        "units": {"gyro": "rad/s; N in rad/sqrt(s)", "accel": "m/s^2; N in m/s/sqrt(s)"},
        "lsb": {"gyro_rad_s": GYRO_LSB, "accel_m_s2": ACCEL_LSB},
        "estimator": "allantools.oadev(rate=100, data_type='freq', taus='octave')",
        "channels": {},
    }
    for ch in CHANNELS:
        x = df[ch].to_numpy()
        taus, adev, _aerr, nclust = allantools.oadev(x, rate=FS, data_type="freq", taus="octave")
        taus, adev = np.asarray(taus), np.asarray(adev)
        k = int(np.argmin(adev))
        lim = taus <= duration / 10
        k10 = int(np.argmin(np.where(lim, adev, np.inf)))
        out["channels"][ch] = {
            "mean": float(x.mean()),
            "std": float(x.std()),
            "oadev": {"tau_s": taus.tolist(), "adev": adev.tolist(), "n": list(map(int, nclust))},
            "line_read": line_read(taus, adev),
            "floor": {
                "adev": float(adev[k]),
                "tau_s": float(taus[k]),
                "is_last_tau": bool(k == len(taus) - 1),
            },
            "floor_tau_le_duration_over_10": {"adev": float(adev[k10]), "tau_s": float(taus[k10])},
            "psd": psd_white(x, (1.0, 25.0)),
        }
    return out


def main() -> None:
    src = Path(sys.argv[1])
    _, raw = read_source(src)
    df = to_frame(raw)
    df.to_parquet(HERE / "mpu6050_still.parquet", index=False, compression="zstd")
    back = pd.read_parquet(HERE / "mpu6050_still.parquet")
    assert back.equals(df)
    ref = references(df)
    (HERE / "reference.json").write_text(json.dumps(ref, indent=1) + "\n")
    for ch, r in ref["channels"].items():
        print(
            ch,
            "N_line",
            r["line_read"]["N"],
            r["line_read"]["tau_range_s"],
            "N_psd",
            round(r["psd"]["N_psd"], 8),
            "flat",
            round(r["psd"]["upper_over_lower_half"], 3),
            "floor",
            r["floor"],
            "floor<=T/10",
            r["floor_tau_le_duration_over_10"],
        )


if __name__ == "__main__":
    main()
