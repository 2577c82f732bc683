"""The presets against the figures printed in the lecture notes (shared/reference)."""

from __future__ import annotations

import math

import pytest

from imuchar.errors import InputError
from imuchar.spec.presets import PRESETS, get_preset

RAD = math.pi / 180.0
FLOOR = math.sqrt(2 * math.log(2) / math.pi)  # IEEE 952 C.1.3: floor = 0.664 B


def _arw_deg_sqrt_h(n: float) -> float:
    return n / RAD * 60.0


def _deg_h(rate: float) -> float:
    return rate / RAD * 3600.0


def test_gg5300() -> None:
    # Lecture, Table 1: ARW 0.2 deg/sqrt(h), bias stability < 70 deg/h.
    spec = get_preset("GG5300")
    assert spec.gyro.N is not None and spec.gyro.B is not None
    assert _arw_deg_sqrt_h(spec.gyro.N) == pytest.approx(0.2, rel=1e-12)
    assert _deg_h(spec.gyro.B * FLOOR) == pytest.approx(70.0, rel=1e-12)
    assert spec.accel.N is None and spec.accel.B is None


def test_gg1320an() -> None:
    # Lecture, Table 1: ARW 0.0035 deg/sqrt(h), bias stability 0.0035 deg/h.
    spec = get_preset("gg1320an")
    assert spec.gyro.N is not None and spec.gyro.B is not None
    assert _arw_deg_sqrt_h(spec.gyro.N) == pytest.approx(0.0035, rel=1e-12)
    assert _deg_h(spec.gyro.B * FLOOR) == pytest.approx(0.0035, rel=1e-12)


def test_xsens_mtx_worst_axis_within_the_lecture_ranges() -> None:
    # Lecture (Allan analysis of an MTx): gyro ARW about 4.6-4.8 deg/sqrt(h), bias instability
    # 32-43 deg/h; accelerometer VRW 0.066-0.12 m/s/sqrt(h); floor 3.0e-4 m/s^2 at worst.
    spec = get_preset("Xsens-MTx")
    g, a = spec.gyro, spec.accel
    assert g.N is not None and g.B is not None and a.N is not None and a.B is not None
    assert 4.6 <= _arw_deg_sqrt_h(g.N) <= 4.8
    assert _deg_h(g.B * FLOOR) == pytest.approx(43.2, rel=1e-12)  # 0.012 deg/s, worst axis
    assert a.N * 60 == pytest.approx(0.12, rel=1e-12)  # 0.0020 m/s/sqrt(s)
    floor = a.B * FLOOR
    assert floor == pytest.approx(3.0e-4, rel=1e-12)
    # The notes' "1.1 m/h^2" is 3e-4 m/s^2 in m/s/h; in m/h^2 it would be 3888.
    assert floor * 3600 == pytest.approx(1.08, rel=1e-12)
    assert floor * 3600**2 == pytest.approx(3888.0, rel=1e-12)
    assert any("misprint" in n for n in spec.notes)


@pytest.mark.parametrize("name", ["MTx", "mtx", "xsens_mtx", "Xsens MTx", "GG1320", "gg5300"])
def test_aliases(name: str) -> None:
    assert get_preset(name) in PRESETS.values()


def test_unknown_preset_lists_them() -> None:
    with pytest.raises(InputError, match="GG5300, GG1320AN, MTx"):
        get_preset("ADIS16448")
