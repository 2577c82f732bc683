"""Noise specifications: datasheet figures, presets, spec files, and unit conversions.

An :class:`~imuchar.spec.model.ImuSpec` holds the IEEE 952 terms of a gyro and an
accelerometer in SI units; it comes from a preset, from the command line (quantities parsed
with pint), or from a JSON file written by ``imuchar allan --json`` or ``imuchar spec --json``.
"""
