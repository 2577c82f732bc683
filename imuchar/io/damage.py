"""Damage met inside a container file: :class:`Damage`, shared by the MCAP, ROS 1 and ROS 2
readers.

A reader raises :class:`Damage` where a record, a chunk or a storage file does not parse, and
catches it itself: what the damage cost becomes a :class:`~imuchar.notices.Notice` in the
container's ``warnings`` (codes ``damage.*``), and reading goes on where it can.  Damage never
leaves the readers; what they raise to their callers is an :class:`~imuchar.errors.ImucharError`.
"""

from __future__ import annotations

from imuchar.errors import LogError
from imuchar.notices import Notice

__all__ = ["MOST_CHANNELS", "Crowded", "Damage", "crowded", "in_file"]


#: The most channels (MCAP) or connections (ROS 1) one file may have: honest logs have tens;
#: a file of 10^5 or 10^6 would make every loop over them a hang.
MOST_CHANNELS = 10_000


class Damage(Exception):
    """A record, a chunk or a file that does not parse; the message says why."""


class Crowded(Exception):
    """A file with more than :data:`MOST_CHANNELS` channels or connections; the message says
    what was counted (``more than 10,000 channels``)."""


def crowded(path: str, exc: Crowded) -> LogError:
    """The error of a reader that met :class:`Crowded` in ``path``."""
    return LogError(
        f"{path}: {exc}; imuchar reads files of at most {MOST_CHANNELS:,}: write the IMU "
        "topics to a file of their own first"
    )


def in_file(path: str, notice: Notice) -> Notice:
    """``notice`` said of the file ``path``: ``path: ...``, the path in its ``file`` field."""
    fields = {**notice.fields, "file": path}
    return Notice("{file}: " + notice.template, fields, notice.code, notice.channel)
