"""imuchar.cli.options.cpus: the CPUs a log is read and analysed on, within a cgroup quota."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from imuchar.cli import options


def _quota_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, v2: str | None,
                 v1: tuple[str, str] | None) -> None:  # fmt: skip
    paths = (tmp_path / "v2" / "cpu.max", tmp_path / "v1" / "cpu.cfs_quota_us")
    if v2 is not None:
        paths[0].parent.mkdir()
        paths[0].write_text(v2)
    if v1 is not None:
        paths[1].parent.mkdir()
        paths[1].write_text(v1[0])
        (paths[1].parent / "cpu.cfs_period_us").write_text(v1[1])
    monkeypatch.setattr(options, "CPU_QUOTA_FILES", tuple(str(p) for p in paths))


@pytest.mark.parametrize(
    ("v2", "v1", "quota"),
    [
        (None, None, None),
        ("max 100000\n", None, None),
        ("150000 100000\n", None, 2),  # 1.5 CPUs: two processes
        ("100000 100000\n", None, 1),
        (None, ("-1\n", "100000\n"), None),
        (None, ("300000\n", "100000\n"), 3),
        ("garbage", None, None),
    ],
)
def test_the_cgroup_quota_caps_the_cpus(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, v2: str | None,
    v1: tuple[str, str] | None, quota: int | None,
) -> None:  # fmt: skip
    _quota_files(tmp_path, monkeypatch, v2, v1)
    assert options._cpu_quota() == quota
    affinity = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    assert options.cpus() == (affinity if quota is None else min(affinity or 1, quota))
