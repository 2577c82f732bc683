"""Independent reference values for the recordings in tests/realdata/ (does NOT import imuchar).

For every folder <name>/ with <name>.parquet this writes <name>/reference.json with, per channel:

  (a) n_line_read: N from the -1/2 line: on the octave taus of allantools.oadev, the local slope
      (centred differences of log adev vs log tau) is taken; the longest run of consecutive taus
      whose slope is within +-0.1 of -0.5 is fitted with log adev = log N - 0.5 log tau (least
      squares with the slope fixed), N = that line at tau = 1 s.  null (with a reason) if no run of
      at least 2 taus exists.
  (b) floor: the minimum octave adev, its tau, and floor / 0.664 (the bias-instability read).
  (c) white level from scipy.signal.welch (Hann, nperseg = 2**14, one-sided PSD S1):
      N_psd = sqrt(median S1 / 2) over the band [1 Hz, fs/4].
  (d) -3 dB band limit: the lowest frequency above fs/10 where the PSD (smoothed over 9 bins)
      falls below half the plateau of (c); null if it never does below Nyquist.
  (e) quantization: if the samples sit on a grid (fewer unique values than 1/20 of the samples),
      the LSB = the most common difference of the sorted unique values (and the smallest one).
  (f) published values: the imu_utils curve in published_curve.csv read the same way as (a)/(b),
      the imu_utils fitted parameters and datasheet figures (see PUBLISHED below), and how close the
      stand-in's own Allan deviation is to the published curve.

Run from the repository root:  python tests/realdata/make_references.py
"""

# ruff: noqa: E501  (long source citations and report lines)
from __future__ import annotations

import json
import math
from pathlib import Path

import allantools
import numpy as np
import pyarrow.parquet as pq
import scipy
from scipy.signal import welch

HERE = Path(__file__).resolve().parent
CHANNELS = [f"{k}_{a}" for k in ("gyro", "accel") for a in "xyz"]
DEG = math.pi / 180.0
G0 = 9.80665

IMU_UTILS = "gaowenliang/imu_utils @ 2cdda91d5b7206517abb080e585c4f2793e523f1"

# Published figures.  imu_utils: data/<name>_imu_param.yaml of the commit above ("gyr_n"/"acc_n"
# are its white-noise fit in rad/s/sqrt(Hz) and m/s^2/sqrt(Hz) per the README, "gyr_w"/"acc_w" its
# bias-instability fit).  Datasheet figures are typical values as printed in the manufacturers'
# data sheets; converted to SI here (N in rad/s/sqrt(Hz) = rad/sqrt(s); B in rad/s or m/s^2).
PUBLISHED = {
    "adis16448_standin": {
        "imu_utils_yaml": {
            "source": IMU_UTILS + " data/16448_imu_param.yaml",
            "gyr_n": {
                "x": 1.9497697212844325e-04,
                "y": 1.8208890417142641e-04,
                "z": 1.8039660253167786e-04,
            },
            "gyr_w": {
                "x": 7.7480963067055273e-05,
                "y": 6.5696944982419141e-05,
                "z": 7.4176689895909121e-05,
            },
            "acc_n": {
                "x": 1.8873639193772013e-03,
                "y": 2.3132372298208183e-03,
                "z": 1.7580850234749105e-03,
            },
            "acc_w": {
                "x": 9.2773313316259773e-04,
                "y": 1.8685315978790539e-03,
                "z": 8.4828460341498479e-04,
            },
        },
        "datasheet": {
            "source": "Analog Devices ADIS16448 data sheet, typical values (not re-checked against a specific revision here)",
            "gyro_arw_deg_per_sqrt_h": 0.66,
            "gyro_N_rad_per_sqrt_s": 0.66 * DEG / 60.0,
            "gyro_in_run_bias_stability_deg_per_h": 14.5,
            "gyro_B_rad_s": 14.5 * DEG / 3600.0,
            "accel_vrw_m_s_per_sqrt_h": 0.11,
            "accel_N_m_s2_per_sqrt_hz": 0.11 / 60.0,
            "accel_in_run_bias_stability_mg": 0.25,
            "accel_B_m_s2": 0.25e-3 * G0,
        },
    },
    "bmi160_standin": {
        "imu_utils_yaml": {
            "source": IMU_UTILS + " data/BMI160_imu_param.yaml",
            "note": "these gyr_n/acc_n are ~sqrt(fs)=14 times the white level of the published BMI160 curve itself "
            "(they look like per-sample standard deviations, not densities); the ADIS16448 and GX4 yaml values agree with their curves",
            "gyr_n": {
                "x": 1.4274184891384049e-03,
                "y": 1.0835399568308625e-03,
                "z": 1.1305042579399798e-03,
            },
            "gyr_w": {
                "x": 3.7205161559693717e-05,
                "y": 2.0725450906070991e-05,
                "z": 2.0935903883161137e-05,
            },
            "acc_n": {
                "x": 1.9234259821164789e-02,
                "y": 1.7581479289213518e-02,
                "z": 2.2830196972067073e-02,
            },
            "acc_w": {
                "x": 3.7855837800027711e-04,
                "y": 5.2561877961900319e-04,
                "z": 6.7529517122379504e-04,
            },
        },
        "datasheet": {
            "source": "Bosch Sensortec BMI160 data sheet, typical values (not re-checked against a specific revision here)",
            "gyro_noise_density_deg_s_per_sqrt_hz": 0.007,
            "gyro_N_rad_per_sqrt_s": 0.007 * DEG,
            "accel_noise_density_ug_per_sqrt_hz": 180.0,
            "accel_N_m_s2_per_sqrt_hz": 180e-6 * G0,
        },
    },
    "gx4_standin": {
        "imu_utils_yaml": {
            "source": IMU_UTILS + " data/gx4_imu_param.yaml",
            "gyr_n": {
                "x": 6.5123262354603977e-05,
                "y": 6.8145374749185235e-05,
                "z": 6.4178112789579618e-05,
            },
            "gyr_w": {
                "x": 4.3243173464588734e-05,
                "y": 4.8543575743410994e-05,
                "z": 4.3283988514239640e-05,
            },
            "acc_n": {
                "x": 9.4100411610227542e-04,
                "y": 8.9052781461271594e-04,
                "z": 8.9245439818990931e-04,
            },
            "acc_w": {
                "x": 4.1585942408095241e-04,
                "y": 4.7210861511524135e-04,
                "z": 4.3476367176760840e-04,
            },
        },
        "datasheet": {
            "source": "LORD MicroStrain 3DM-GX4-25 data sheet, typical values (not re-checked against a specific revision here)",
            "gyro_noise_density_deg_s_per_sqrt_hz": 0.005,
            "gyro_N_rad_per_sqrt_s": 0.005 * DEG,
            "gyro_bias_instability_deg_per_h": 8.0,
            "gyro_B_rad_s": 8.0 * DEG / 3600.0,
            "accel_noise_density_ug_per_sqrt_hz": 100.0,
            "accel_N_m_s2_per_sqrt_hz": 100e-6 * G0,
            "accel_bias_instability_mg": 0.04,
            "accel_B_m_s2": 0.04e-3 * G0,
        },
    },
}


def line_read(tau: np.ndarray, adev: np.ndarray) -> dict:
    lt, la = np.log(tau), np.log(adev)
    slope = np.gradient(la, lt)
    ok = np.abs(slope + 0.5) <= 0.1
    best, start = (0, 0), None
    for i, v in enumerate([*list(ok), False]):
        if v and start is None:
            start = i
        if not v and start is not None:
            if i - start > best[1] - best[0]:
                best = (start, i)
            start = None
    if best[1] - best[0] < 2:
        return {
            "N": None,
            "reason": "no two consecutive octave taus with local slope within -0.5 +- 0.1",
            "slopes": [round(float(s), 3) for s in slope],
        }
    sel = slice(*best)
    logN = float(np.mean(la[sel] + 0.5 * lt[sel]))
    return {
        "N": math.exp(logN),
        "taus_used_s": [float(t) for t in tau[sel]],
        "slopes_there": [round(float(s), 3) for s in slope[sel]],
    }


def floor_read(tau: np.ndarray, adev: np.ndarray, duration: float | None = None) -> dict:
    i = int(np.argmin(adev))
    out = {
        "floor": float(adev[i]),
        "tau_s": float(tau[i]),
        "floor_over_0.664": float(adev[i] / 0.664),
        "at_longest_tau": bool(i == len(adev) - 1),
    }
    if duration is not None:
        # the last octaves rest on a handful of clusters; the minimum over tau <= duration/10
        # (at least ~10 independent clusters) is the steadier read
        ok = tau <= duration / 10
        j = int(np.argmin(np.where(ok, adev, np.inf)))
        out["floor_tau_le_T_over_10"] = {
            "floor": float(adev[j]),
            "tau_s": float(tau[j]),
            "floor_over_0.664": float(adev[j] / 0.664),
        }
    return out


def psd_reads(y: np.ndarray, fs: float) -> dict:
    f, S1 = welch(y - y.mean(), fs=fs, window="hann", nperseg=2**14, detrend="constant")
    band = (f >= 1.0) & (f <= fs / 4)
    plateau = float(np.median(S1[band]))
    lo = float(np.median(S1[(f >= 1.0) & (f <= fs / 16)]))
    hi = float(np.median(S1[(f >= fs / 8) & (f <= fs / 4)]))
    smooth = np.convolve(S1, np.ones(9) / 9, mode="same")
    above = (f > fs / 10) & (f < fs / 2 * 0.98)
    below = np.where(above & (smooth < plateau / 2))[0]
    return {
        "welch": "hann, nperseg=16384, one-sided",
        "band_hz": [1.0, fs / 4],
        "S1_median": plateau,
        "N_psd": math.sqrt(plateau / 2),
        "flatness_hi_over_lo": hi / lo,
        "band_limit_3db_hz": float(f[below[0]]) if len(below) else None,
        "band_limit_note": None if len(below) else "PSD stays above half the plateau up to Nyquist",
    }


def quant_read(y: np.ndarray) -> dict:
    u = np.unique(y)
    if len(u) > len(y) / 20:
        return {"on_grid": False, "unique_values": len(u)}
    d = np.diff(u)
    vals, counts = np.unique(np.round(d, 15), return_counts=True)
    return {
        "on_grid": True,
        "unique_values": len(u),
        "lsb_mode": float(vals[np.argmax(counts)]),
        "lsb_min": float(d.min()),
    }


def read_curve(path: Path) -> dict[str, np.ndarray]:
    lines = [ln for ln in path.read_text().splitlines() if not ln.startswith("#")]
    names = lines[0].split(",")
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    return {n: data[:, i] for i, n in enumerate(names)}


def published_octave(tau: np.ndarray, adev: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The published curve at the octave taus dt*2^k it spans (log-log interpolation)."""
    octs = dt * 2.0 ** np.arange(0, 40)
    octs = octs[(octs >= tau[0]) & (octs <= tau[-1])]
    return octs, np.exp(np.interp(np.log(octs), np.log(tau), np.log(adev)))


def main() -> None:
    for d in sorted(p for p in HERE.iterdir() if p.is_dir() and (p / f"{p.name}.parquet").exists()):
        table = pq.read_table(d / f"{d.name}.parquet")
        t = table.column("t").to_numpy()
        fs = 1.0 / float(np.median(np.diff(t)))
        out = {
            "generator": "tests/realdata/make_references.py (no imuchar import)",
            "versions": {
                "allantools": allantools.__version__,
                "numpy": np.__version__,
                "scipy": scipy.__version__,
            },
            "file": f"{d.name}.parquet",
            "fs_hz": fs,
            "samples": len(t),
            "duration_s": float(t[-1] - t[0] + 1.0 / fs),
            "units": {
                "gyro": "rad/s; N in rad/sqrt(s) (= rad/s/sqrt(Hz)); floor and B in rad/s",
                "accel": "m/s^2; N in m/s/sqrt(s) (= m/s^2/sqrt(Hz)); floor and B in m/s^2",
            },
            "channels": {},
        }
        curve = (
            read_curve(d / "published_curve.csv") if (d / "published_curve.csv").exists() else None
        )
        for ch in CHANNELS:
            if ch not in table.column_names:
                continue
            y = table.column(ch).to_numpy().astype(np.float64)
            taus, adev, _err, _n = allantools.oadev(y, rate=fs, data_type="freq", taus="octave")
            keep = adev > 0
            taus, adev = np.asarray(taus)[keep], np.asarray(adev)[keep]
            rec = {
                "octave_taus_s": [float(v) for v in taus],
                "octave_adev": [float(v) for v in adev],
                "n_line_read": line_read(taus, adev),
                "floor": floor_read(taus, adev, out["duration_s"]),
                "psd": psd_reads(y, fs),
                "quantization": quant_read(y),
            }
            if curve is not None:
                ptau, pad = curve["tau_s"], curve[ch]
                otau, oad = published_octave(ptau, pad, 1.0 / fs)
                # stand-in vs published on the published taus the stand-in resolves (tau <= duration/10)
                cmp_tau = ptau[(ptau >= 4.0 / fs) & (ptau <= out["duration_s"] / 10)]
                st, sa, _e, _n = allantools.oadev(y, rate=fs, data_type="freq", taus=cmp_tau)
                pub_at = np.exp(np.interp(np.log(st), np.log(ptau), np.log(pad)))
                ratio = np.asarray(sa) / pub_at
                rec["published_curve"] = {
                    "n_line_read": line_read(otau, oad),
                    "floor": floor_read(ptau, pad),
                    "standin_over_published_adev": {
                        "taus_s": [float(v) for v in st],
                        "ratio": [round(float(v), 4) for v in ratio],
                        "max_abs_dev": float(np.max(np.abs(ratio - 1.0))),
                    },
                }
            out["channels"][ch] = rec
        if d.name in PUBLISHED:
            out["published"] = PUBLISHED[d.name]
        (d / "reference.json").write_text(json.dumps(out, indent=1) + "\n")
        print("wrote", d / "reference.json")
        for ch, rec in out["channels"].items():
            nl = rec["n_line_read"]
            pc = rec.get("published_curve", {})
            print(
                f"  {ch}: N_line={nl['N'] if nl['N'] is None else f'{nl[chr(78)]:.4g}'}"
                f" floor={rec['floor']['floor']:.4g}@{rec['floor']['tau_s']:.4g}s B_read={rec['floor']['floor_over_0.664']:.4g}"
                f" floor(T/10)={rec['floor']['floor_tau_le_T_over_10']['floor']:.4g}@{rec['floor']['floor_tau_le_T_over_10']['tau_s']:.4g}s"
                f" N_psd={rec['psd']['N_psd']:.4g} flat={rec['psd']['flatness_hi_over_lo']:.3f}"
                f" bw={rec['psd']['band_limit_3db_hz']} lsb={rec['quantization'].get('lsb_mode')}"
                + (
                    f" | pub N_line={pc['n_line_read']['N']} floor={pc['floor']['floor']:.4g}@{pc['floor']['tau_s']:.4g}"
                    f" standin/pub max dev {pc['standin_over_published_adev']['max_abs_dev']:.3f}"
                    if pc
                    else ""
                )
            )


if __name__ == "__main__":
    main()
