"""Damage met inside a container file: :class:`Damage`, shared by the MCAP, ROS 1 and ROS 2
readers.

A reader raises :class:`Damage` where a record, a chunk or a storage file does not parse, and
catches it itself: what the damage cost becomes a :class:`~imuchar.notices.Notice` in the
container's ``warnings`` (codes ``damage.*``), and reading goes on where it can.  Damage never
leaves the readers; what they raise to their callers is an :class:`~imuchar.errors.ImucharError`.
"""

from __future__ import annotations

from imuchar.notices import Notice

__all__ = ["Damage", "in_file"]


class Damage(Exception):
    """A record, a chunk or a file that does not parse; the message says why."""


def in_file(path: str, notice: Notice) -> Notice:
    """``notice`` said of the file ``path``: ``path: ...``, the path in its ``file`` field."""
    fields = {**notice.fields, "file": path}
    return Notice("{file}: " + notice.template, fields, notice.code, notice.channel)
