"""Datasheet presets of the devices the lecture notes quote.

Sources: the lecture notes in ``shared/reference`` (Table 1, Honeywell GG1320AN and GG5300;
the Allan analysis of an Xsens MTx, after Woodman 2007).  A datasheet's "bias stability" is
read, as the notes read an Allan plot, as the floor of the Allan deviation; the IEEE
coefficient is ``B = floor / 0.664``.  Where the source gives each axis, the preset takes the
worst axis, as Kalibr's imu.yaml does.
"""

from __future__ import annotations

from imuchar.errors import OptionError
from imuchar.spec.model import FLICKER_FLOOR, ImuSpec, SensorSpec
from imuchar.units import DEG, HOUR, SQRT_HOUR

_DEG_SQRT_H = DEG / SQRT_HOUR  # 1 deg/sqrt(h) in rad/sqrt(s)
_DEG_H = DEG / HOUR  # 1 deg/h in rad/s


def _gyro_only(name: str, arw: float, floor_deg_h: float, note: str) -> ImuSpec:
    return ImuSpec(
        gyro=SensorSpec("gyro", N=arw * _DEG_SQRT_H, B=floor_deg_h * _DEG_H / FLICKER_FLOOR),
        accel=SensorSpec("accel"),
        source=f"preset {name}",
        notes=(note,),
    )


PRESETS: dict[str, ImuSpec] = {
    "GG5300": _gyro_only(
        "GG5300",
        0.2,
        70.0,
        "Honeywell GG5300 MEMS gyro: ARW 0.2 deg/sqrt(h), bias stability < 70 deg/h "
        "(the bound taken as the Allan floor); gyro only",
    ),
    "GG1320AN": _gyro_only(
        "GG1320AN",
        0.0035,
        0.0035,
        "Honeywell GG1320AN ring laser gyro: ARW 0.0035 deg/sqrt(h), bias stability "
        "0.0035 deg/h (taken as the Allan floor); gyro only",
    ),
    "MTx": ImuSpec(
        gyro=SensorSpec(
            "gyro",
            # ARW 0.075-0.079 deg/sqrt(s) = 4.6-4.8 deg/sqrt(h); floor 0.009-0.012 deg/s.
            N=0.079 * DEG,
            B=0.012 * DEG / FLICKER_FLOOR,
            floor_tau_s=270.0,  # the z axis's floor, the worst
        ),
        accel=SensorSpec(
            "accel",
            # VRW 0.0011-0.0020 m/s/sqrt(s) = 0.066-0.12 m/s/sqrt(h); floor 2.6-3.0e-4 m/s^2.
            N=0.0020,
            B=3.0e-4 / FLICKER_FLOOR,
            floor_tau_s=670.0,  # the x axis's floor, the worst
        ),
        rate_hz=100.0,
        source="preset MTx",
        notes=(
            "Xsens MTx, from the Allan analysis in the lecture notes (worst axis): gyro ARW "
            "0.079 deg/sqrt(s) = 4.7 deg/sqrt(h), floor 0.012 deg/s = 43 deg/h; accelerometer "
            "VRW 0.0020 m/s/sqrt(s) = 0.12 m/s/sqrt(h), floor 3.0e-4 m/s^2",
            "the notes print the accelerometer floor as '1.1 m/h^2'; 3.0e-4 m/s^2 is "
            "1.1 m/s/h (or 3888 m/h^2): the unit there is a misprint",
            "rate 100 Hz is the MTx's default output rate (an assumption, not from the notes)",
        ),
    ),
}

#: Other spellings accepted for the preset names (case is ignored too).
ALIASES: dict[str, str] = {
    "xsens-mtx": "MTx", "xsens_mtx": "MTx", "xsensmtx": "MTx",
    "honeywell-gg5300": "GG5300", "honeywell-gg1320an": "GG1320AN", "gg1320": "GG1320AN",
}  # fmt: skip


def get_preset(name: str) -> ImuSpec:
    """A preset by name (case-insensitive; ``Xsens-MTx`` and the like accepted).

    Raises
    ------
    InputError
        If there is no such preset; the message lists them.
    """
    key = name.strip().lower().replace(" ", "-")
    for preset in PRESETS:
        if preset.lower() == key:
            return PRESETS[preset]
    if key in ALIASES:
        return PRESETS[ALIASES[key]]
    raise OptionError("preset", name, "no such preset", tuple(PRESETS))
