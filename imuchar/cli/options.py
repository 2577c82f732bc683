"""Option types that several commands share."""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import click

from imuchar.errors import InputError

#: The plot formats every command writes.
PLOT_FORMATS = ("png", "svg", "pdf")


def write_outputs(
    texts: Mapping[str, str],
    plot_path: str | None = None,
    figure: Callable[[], Any] | None = None,
    save: Callable[[Any, str, str], None] | None = None,
) -> None:
    """Each text to its file, then the plot that ``figure()`` draws, saved by ``save(fig,
    path, format)`` (default :func:`imuchar.plot.allan.save_figure`, imported then): every
    one atomically (complete, or the old file left as it was)."""
    from imuchar.io.atomic import atomic_output

    for path, text in texts.items():
        with atomic_output(path) as tmp:
            tmp.write_text(text, encoding="utf-8")
    if plot_path and figure is not None:
        if save is None:
            from imuchar.plot.allan import save_figure

            save = save_figure
        fig = figure()
        with atomic_output(plot_path) as tmp:
            save(fig, str(tmp), plot_path.rsplit(".", 1)[-1].lower())


def check_output(path: str | None, suffixes: tuple[str, ...] | None = None) -> None:
    """Fail before the work, not after it, if an output cannot be written.

    ``suffixes`` are the formats the output may have (e.g. :data:`PLOT_FORMATS`).
    """
    from pathlib import Path

    if path is None:
        return
    target = Path(path)
    if suffixes is not None and target.suffix.lower().lstrip(".") not in suffixes:
        raise InputError(
            f"cannot write plot {path}: unknown format {target.suffix or '(none)'}; "
            f"use a name ending in {', '.join('.' + s for s in suffixes)}"
        )
    folder = target.parent
    if not folder.is_dir():
        raise InputError(f"cannot write {path}: folder {folder} does not exist; create it first")
    if target.is_dir():
        raise InputError(f"cannot write {path}: it is a folder; give a file name")
    from imuchar.io.atomic import not_a_file

    kind = not_a_file(target)
    if kind is not None:
        raise InputError(
            f"cannot write {path}: it is {kind}, not a file, and an output replaces its path; "
            "give a file name"
        )
    import os

    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(
            f"cannot write {path}: folder {folder} is not writable (permission denied); "
            "choose a folder you can write to"
        )


def make_folder(path: str, option: str) -> None:
    """The output folder ``path``, created with its parents if missing (``--out-dir``).

    Raises
    ------
    InputError
        If a file (not a folder) is at the path or at one of its parents, or the folder cannot
        be created or written (permissions).
    """
    import os
    from pathlib import Path

    folder = Path(path)
    blocked = next((p for p in (folder, *folder.parents) if p.exists() and not p.is_dir()), None)
    if blocked is not None:
        what = "is a file" if blocked == folder else f"is inside {blocked}, a file"
        raise InputError(
            f"{option} {path} {what}, not a folder; give a folder name (it is created if missing)"
        )
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(
            f"{option} {path}: cannot create the folder ({exc.strerror or exc}); choose a "
            "folder you can write to"
        ) from exc
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(
            f"{option} {path}: the folder is not writable (permission denied); choose a folder "
            "you can write to"
        )


def check_outputs(inputs: Sequence[str], outputs: Mapping[str, str | None]) -> None:
    """Fail before the work if two outputs share a file, or an output is one of the inputs.

    Parameters
    ----------
    inputs : sequence of str
        The logs (or other files) the command reads.
    outputs : mapping of str to str or None
        Option (``--json``) to the path it names, None when not given.

    Raises
    ------
    InputError
        Naming the file and the options: writing it would overwrite the input being read, or
        one output would replace another.
    """
    import os
    from pathlib import Path

    def same(a: str, b: str) -> bool:
        try:
            return os.path.samefile(a, b)
        except OSError:
            return Path(a).resolve() == Path(b).resolve()

    named = [(option, path) for option, path in outputs.items() if path]
    for k, (option, path) in enumerate(named):
        for log in inputs:
            if same(path, log):
                raise InputError(
                    f"cannot write {path}: {option} names the log being read, which would be "
                    "overwritten; give the output another name"
                )
        for other, other_path in named[k + 1 :]:
            if same(path, other_path):
                raise InputError(
                    f"cannot write {path}: both {option} and {other} name it, and one would "
                    "replace the other; give each its own file"
                )


_SECONDS_PER: dict[str, float] = {
    "s": 1.0,
    "sec": 1.0,
    "m": 60.0,
    "min": 60.0,
    "h": 3600.0,
    "d": 86400.0,
}
_NUMBER = r"(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_PART = re.compile(rf"({_NUMBER})\s*([a-zA-Z]+)\s*")
_BARE = re.compile(rf"{_NUMBER}")
_HELP = "use seconds (3600) or numbers with units: 90s, 20m, 2h, 1h30m (s, m or min, h, d)"


def parse_duration(text: str) -> float:
    """A duration in seconds from text such as ``3600``, ``90s``, ``20m``, ``2h`` or ``1h30m``.

    Parameters
    ----------
    text : str
        A plain number (seconds), or one or more numbers each followed by a unit: ``s`` or
        ``sec``, ``m`` or ``min`` (minutes), ``h``, ``d``; case and spaces between parts do not
        matter.  No sign: a duration is never negative.

    Returns
    -------
    float
        Seconds, finite and >= 0.

    Raises
    ------
    InputError
        If the text is not a duration, or it overflows.

    Examples
    --------
    >>> parse_duration("20m"), parse_duration("1h30m"), parse_duration("3600")
    (1200.0, 5400.0, 3600.0)
    """
    stripped = str(text).strip()
    if _BARE.fullmatch(stripped):
        seconds = float(stripped)
    else:
        seconds = 0.0
        position = 0
        while position < len(stripped):
            match = _PART.match(stripped, position)
            unit = match.group(2).lower() if match else ""
            if match is None or unit not in _SECONDS_PER:
                raise InputError(f"{text!r} is not a duration; {_HELP}")
            seconds += float(match.group(1)) * _SECONDS_PER[unit]
            position = match.end()
        if position == 0:
            raise InputError(f"{text!r} is not a duration; {_HELP}")
    if not math.isfinite(seconds):
        raise InputError(f"duration {text!r} is too long to represent; {_HELP}")
    return seconds


if TYPE_CHECKING:
    _FloatParamType = click.ParamType[float]  # generic from click 8.2
else:
    _FloatParamType = click.ParamType


class DurationType(_FloatParamType):
    """A click type that reads :func:`parse_duration` text and gives seconds (float)."""

    name = "duration"

    def convert(
        self, value: Any, param: click.Parameter | None, ctx: click.Context | None
    ) -> float:
        if isinstance(value, float):
            return value
        if str(value).strip().startswith("-"):
            self.fail(f"{value}: a duration cannot be negative; give e.g. 60, 90s, 2h", param, ctx)
        try:
            return parse_duration(value)
        except InputError as exc:
            self.fail(str(exc), param, ctx)


DURATION = DurationType()
"""Use as ``type=DURATION``: ``--duration 20m`` arrives as ``1200.0``."""

if TYPE_CHECKING:
    _StrParamType = click.ParamType[str]
else:
    _StrParamType = click.ParamType


class QuantityType(_StrParamType):
    """A click type for a figure with its unit (``'0.2 deg/sqrt(h)'``) of one kind: checked
    with :func:`imuchar.spec.quantities.parse_quantity` (a bad one is a usage error), passed on
    as the text."""

    name = "quantity"

    def __init__(self, kind: str, sensor: str | None = None) -> None:
        self.kind, self.sensor = kind, sensor

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> str:
        from imuchar.spec.quantities import parse_quantity

        try:
            parse_quantity(str(value), self.kind, self.sensor)  # type: ignore[arg-type]
        except InputError as exc:
            self.fail(str(exc), param, ctx)
        return str(value)


#: Where a container's CPU quota is (cgroup v2, then v1): a quota of 2 CPUs on a 16-CPU host.
CPU_QUOTA_FILES = ("/sys/fs/cgroup/cpu.max", "/sys/fs/cgroup/cpu/cpu.cfs_quota_us")


def cpus() -> int:
    """The CPUs this process may run on (its affinity, within a cgroup CPU quota if any): how
    many parts one log is read and analysed in."""
    import os

    if hasattr(os, "sched_getaffinity"):
        n = max(1, len(os.sched_getaffinity(0)))
    else:
        n = os.cpu_count() or 1
    quota = _cpu_quota()
    return n if quota is None else max(1, min(n, quota))


def _cpu_quota() -> int | None:
    """CPUs the cgroup quota allows (rounded up), or None without a quota."""
    import math
    from pathlib import Path

    v2, v1 = (Path(p) for p in CPU_QUOTA_FILES)
    try:
        if v2.is_file():
            quota, period = v2.read_text().split()[:2]
            return None if quota == "max" else math.ceil(int(quota) / int(period))
        if v1.is_file():
            quota = v1.read_text().strip()
            period = (v1.parent / "cpu.cfs_period_us").read_text().strip()
            return None if int(quota) <= 0 else math.ceil(int(quota) / int(period))
    except (OSError, ValueError):
        return None
    return None
