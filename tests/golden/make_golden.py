"""Write the golden JSON outputs of `imuchar allan`, `spec`, `psd` and `drift` on sample_data/.

Run from the repository's top, ``python tests/golden/make_golden.py``, only when an output is
meant to change (say why in the commit); tests/golden/test_golden.py compares every run of
the commands against these files, version strings aside.
"""

from __future__ import annotations

import sys
from pathlib import Path

from click.testing import CliRunner

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))
from tests.golden.test_golden import CASES, run_case  # noqa: E402


def main() -> None:
    for name, args in CASES.items():
        text = run_case(CliRunner(), args, HERE / f"{name}.json")
        print(name, len(text), "bytes")


if __name__ == "__main__":
    main()
