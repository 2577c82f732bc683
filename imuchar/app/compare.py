"""Several logs side by side: each analysed on its own, their terms compared (``imuchar allan
a.mcap b.bag ...``).  Test benches use this to hold many units of one model against each other.

:func:`analyse_logs` reads and analyses each log (in parallel processes with ``jobs > 1``),
writes each log's own outputs where asked, and returns a :class:`Comparison` of compact
summaries: the terms with their sigmas and the curves, not the samples.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from imuchar.errors import ImucharError, InputError
from imuchar.records import Sensor
from imuchar.units import DATASHEET

SCHEMA = "imuchar.allan-compare/1"
#: The terms the comparison shows (the ones a filter needs, and the floor's coefficient).
COMPARED = ("N", "B", "K")
#: Suffixes of the files a folder of logs is searched for (ROS 2 bags are folders).
LOG_SUFFIXES = (".mcap", ".bag", ".db3", ".parquet", ".pq", ".csv", ".txt")

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class ChannelSummary:
    """One axis of one log: its terms (SI, None if not resolved) and its curve."""

    name: str
    sensor: Sensor
    terms: dict[str, float | None]
    sigmas: dict[str, float | None]
    tau_s: FloatArray
    deviation: FloatArray


@dataclass(frozen=True)
class LogSummary:
    """What the comparison keeps of one log; ``error`` is set (and the rest empty) if it failed.

    Attributes
    ----------
    path : str
    label : str
        A short unique name for tables and legends (the file name, made unique).
    rate_hz, duration_s : float
    channels : tuple of ChannelSummary
    warnings : tuple of str
    error : str or None
        The one-line error of a log that could not be analysed.
    outputs : tuple of str
        The files written for this log.
    """

    path: str
    label: str
    rate_hz: float = math.nan
    duration_s: float = math.nan
    channels: tuple[ChannelSummary, ...] = ()
    warnings: tuple[str, ...] = ()
    error: str | None = None
    outputs: tuple[str, ...] = ()

    def channel(self, name: str) -> ChannelSummary | None:
        """The channel called ``name`` (``gyro_x``...), or None."""
        return next((c for c in self.channels if c.name == name), None)


@dataclass(frozen=True)
class Comparison:
    """Every log's summary, in the order given."""

    logs: tuple[LogSummary, ...]
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def failed(self) -> tuple[LogSummary, ...]:
        """The logs that could not be analysed."""
        return tuple(s for s in self.logs if s.error is not None)

    @property
    def channel_names(self) -> tuple[str, ...]:
        """Every channel that some log has, gyro first, in axis order."""
        names = {c.name for s in self.logs for c in s.channels}
        order = [f"{s}_{a}" for s in ("gyro", "accel") for a in "xyz"]
        return tuple(n for n in order if n in names)


def expand_logs(paths: Sequence[str]) -> list[str]:
    """The logs named: files and ROS 2 bags as given, folders of logs replaced by their logs.

    Raises
    ------
    InputError
        If a folder that is not a ROS 2 bag holds no log.
    """
    out: list[str] = []
    for text in paths:
        path = Path(text)
        if not path.is_dir() or _is_bag_folder(path):
            out.append(text)
            continue
        found = sorted(
            str(p) for p in path.iterdir()
            if (p.is_file() and p.suffix.lower() in LOG_SUFFIXES and not p.name.startswith("."))
            or (p.is_dir() and _is_bag_folder(p))
        )  # fmt: skip
        if not found:
            raise InputError(
                f"{text} is a folder with no logs in it (looked for {', '.join(LOG_SUFFIXES)} "
                "files and ROS 2 bag folders); give the logs themselves"
            )
        out.extend(found)
    return out


def _is_bag_folder(path: Path) -> bool:
    """A ROS 2 bag: it has its metadata.yaml, or (a bag that lost it) its only log files are
    .db3 storage files or a single .mcap file.  Any other folder is a folder of logs."""
    if (path / "metadata.yaml").is_file():
        return True
    files = [p for p in path.iterdir() if p.is_file() and p.suffix.lower() in LOG_SUFFIXES]
    suffixes = [p.suffix.lower() for p in files]
    return bool(files) and (set(suffixes) == {".db3"} or suffixes == [".mcap"])


def labels(paths: Sequence[str]) -> list[str]:
    """Short unique names: the file names, with the parent folder where two collide."""
    names = [Path(p.rstrip("/")).name for p in paths]
    clash = {n for n in names if names.count(n) > 1}
    names = [
        str(Path(*Path(p.rstrip("/")).parts[-2:])) if n in clash else n
        for p, n in zip(paths, names, strict=True)
    ]
    seen: dict[str, int] = {}
    out = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name}#{seen[name]}")
    return out


def summarise(analysis: Any, path: str, label: str, outputs: Sequence[str] = ()) -> LogSummary:
    """The :class:`LogSummary` of a :class:`~imuchar.analysis.LogAnalysis`."""
    channels = tuple(
        ChannelSummary(
            name=ch.name,
            sensor=ch.sensor,
            terms={k: ch.fit[k].value for k in COMPARED},
            sigmas={k: ch.fit[k].sigma for k in COMPARED},
            tau_s=np.asarray(ch.curve.tau_s, dtype=np.float64),
            deviation=np.asarray(ch.curve.deviation, dtype=np.float64),
        )
        for ch in analysis.channels
    )
    first = analysis.log.sensors[0].timing
    return LogSummary(
        path=path, label=label, rate_hz=first.rate_hz, duration_s=first.duration_s,
        channels=channels, warnings=tuple(analysis.warnings), outputs=tuple(outputs),
    )  # fmt: skip


@dataclass(frozen=True)
class _Job:
    """One log's work, sent to a worker process (picklable)."""

    path: str
    label: str
    reader: dict[str, Any]
    analysis: dict[str, Any]
    out_dir: str | None
    plot_format: str | None


def _run(job: _Job) -> LogSummary:
    """Read, analyse, write this log's outputs; an ImucharError becomes the summary's error."""
    from imuchar.analysis import analyse_log
    from imuchar.atomic import atomic_output
    from imuchar.io import read_log
    from imuchar.render.allan import to_json_text

    try:
        log = read_log(job.path, **job.reader)
        analysis = analyse_log(log, **job.analysis)
        outputs: list[str] = []
        if job.out_dir is not None:
            stem = Path(job.out_dir) / _safe(job.label)
            target = f"{stem}.json"
            with atomic_output(target) as tmp:
                tmp.write_text(to_json_text(analysis), encoding="utf-8")
            outputs.append(target)
            if job.plot_format is not None:
                from imuchar.plot.allan import allan_figure, save_figure

                target = f"{stem}.{job.plot_format}"
                with atomic_output(target) as tmp:
                    save_figure(allan_figure(analysis), str(tmp), job.plot_format)
                outputs.append(target)
        return summarise(analysis, job.path, job.label, outputs)
    except ImucharError as exc:
        return LogSummary(path=job.path, label=job.label, error=str(exc))


def _safe(label: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in label)


def analyse_logs(
    paths: Sequence[str],
    *,
    jobs: int = 1,
    processes: int = 1,
    reader: dict[str, Any] | None = None,
    analysis: dict[str, Any] | None = None,
    out_dir: str | os.PathLike[str] | None = None,
    plot_format: str | None = None,
    on_done: Callable[[LogSummary], None] | None = None,
) -> Comparison:
    """Analyse several logs, each on its own, and gather their summaries.

    Parameters
    ----------
    paths : sequence of str
        The logs (see :func:`expand_logs` for folders).
    jobs : int
        Worker processes; 1 analyses the logs one after the other in this process.
    processes : int
        The ``processes`` of :func:`imuchar.read_log` and
        :func:`imuchar.analysis.analyse_log` for each log.
    reader, analysis : dict
        Keyword arguments of :func:`imuchar.read_log` and :func:`imuchar.analysis.analyse_log`,
        the same for every log.
    out_dir : path, optional
        Where each log's ``LABEL.json`` (and ``LABEL.<plot_format>``) go.
    plot_format : {"png", "svg", "pdf"}, optional
        Also plot each log into ``out_dir``.
    on_done : callable, optional
        Called with each summary as it completes (in completion order), e.g. to report.

    Returns
    -------
    Comparison
        In the order of ``paths``; a log that failed has its ``error`` set: the others are
        analysed all the same.
    """
    if jobs < 1:
        raise InputError(f"--jobs {jobs}: give at least 1")
    names = labels(paths)
    work = [
        _Job(p, n, {**(reader or {}), "processes": processes},
             {**(analysis or {}), "processes": processes},
             None if out_dir is None else str(out_dir), plot_format)
        for p, n in zip(paths, names, strict=True)
    ]  # fmt: skip
    results: dict[str, LogSummary] = {}
    if jobs == 1 or len(work) == 1:
        for job in work:
            results[job.label] = _run(job)
            if on_done:
                on_done(results[job.label])
    else:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=min(jobs, len(work))) as pool:
            futures = {pool.submit(_run, job): job for job in work}
            for future in as_completed(futures):
                summary = future.result()
                results[summary.label] = summary
                if on_done:
                    on_done(summary)
    return Comparison(tuple(results[n] for n in names), dict(analysis or {}))


def _fmt(value: float | None, sigma: float | None, per_si: float) -> str:
    if value is None:
        return "-"
    text = f"{value * per_si:.4g}"
    if sigma is not None and math.isfinite(sigma):
        text += f" ±{sigma * per_si:.2g}"
    return text


def comparison_table(comparison: Comparison) -> str:
    """The terms of every log side by side: one block per sensor and term, a row per log."""
    from imuchar.units import TERM_TITLES

    lines: list[str] = []
    names = comparison.channel_names
    width = max([len(s.label) for s in comparison.logs] + [3])
    for sensor in ("gyro", "accel"):
        mine = [n for n in names if n.startswith(sensor)]
        if not mine:
            continue
        for term in COMPARED:
            unit = DATASHEET[sensor][term]
            lines.append(f"{sensor} {term} ({TERM_TITLES[sensor][term]}), {unit.label}, ±1 sigma")
            lines.append(f"  {'log':<{width}}" + "".join(f"{n[-1]:>20}" for n in mine))
            for s in comparison.logs:
                if s.error is not None:
                    lines.append(f"  {s.label:<{width}}  failed: see the error above")
                    continue
                cells = []
                for n in mine:
                    ch = s.channel(n)
                    cells.append(
                        "-" if ch is None else _fmt(ch.terms[term], ch.sigmas[term], unit.per_si)
                    )
                lines.append(f"  {s.label:<{width}}" + "".join(f"{c:>20}" for c in cells))
            lines.append("")
    lines.append("- : not resolved on that log (see its warnings)")
    return "\n".join(lines) + "\n"


def comparison_json(comparison: Comparison) -> str:
    """The ``imuchar.allan-compare/1`` document (SI, ``null`` = not resolved)."""
    from imuchar import __version__

    def num(v: float | None) -> float | None:
        return None if v is None or not math.isfinite(v) else float(v)

    doc = {
        "schema": SCHEMA,
        "imuchar_version": __version__,
        "options": {
            k: v for k, v in comparison.options.items() if isinstance(v, str | float | int)
        },
        "logs": [
            {
                "path": s.path, "label": s.label, "error": s.error,
                "rate_hz": num(s.rate_hz), "duration_s": num(s.duration_s),
                "outputs": list(s.outputs), "warnings": list(s.warnings),
                "channels": {
                    c.name: {
                        "sensor": c.sensor,
                        "terms": {k: num(c.terms[k]) for k in COMPARED},
                        "term_sigma": {k: num(c.sigmas[k]) for k in COMPARED},
                    }
                    for c in s.channels
                },
            }
            for s in comparison.logs
        ],
    }  # fmt: skip
    return json.dumps(doc, indent=1, allow_nan=False) + "\n"


def comparison_csv(comparison: Comparison) -> str:
    """Long-form CSV: log, channel, term, SI value and sigma, datasheet value and unit."""
    rows = ["log,path,channel,sensor,term,value_si,sigma_si,value_datasheet,unit_datasheet"]
    for s in comparison.logs:
        for c in s.channels:
            for term in COMPARED:
                unit = DATASHEET[c.sensor][term]
                v, sg = c.terms[term], c.sigmas[term]
                shown = "" if v is None else f"{v * unit.per_si:.8g}"
                rows.append(
                    f"{s.label},{s.path},{c.name},{c.sensor},{term},"
                    f"{'' if v is None else f'{v:.8g}'},{'' if sg is None else f'{sg:.8g}'},"
                    f"{shown},{unit.label}"
                )
    return "\n".join(rows) + "\n"
