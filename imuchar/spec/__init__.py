"""Noise specifications: datasheet figures, presets, spec files, and unit conversions.

An :class:`~imuchar.spec.model.ImuSpec` holds the IEEE 952 terms of a gyro and an
accelerometer in SI units; it comes from a preset, from the command line (quantities parsed
with pint), or from the JSON file of ``imuchar allan`` or ``imuchar spec``.

- ``model``: the records; ``quantities``: text with units to SI (pint); ``presets``;
  ``files``: ``imuchar.spec/1`` and ``imuchar.allan/1`` documents.
- ``conversions``: every white-noise form (random walk, noise density, PSD one- and
  two-sided, per-sample sigma) and every term in every datasheet unit; ``figures``: a spec's
  terms as those figures.
- ``datasheet``: a spec from datasheet figures over a preset or a file.  Their renderings
  (text, the Kalibr ``imu.yaml``) are in :mod:`imuchar.render`.
"""
