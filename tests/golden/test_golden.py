"""Every JSON output on the files of sample_data/ stays what it was (version strings aside).

The files beside this test were written by ``python tests/golden/make_golden.py``; a change
that means to alter an output rewrites them, and says so in its commit.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from imuchar.cli.main import cli

HERE = Path(__file__).resolve().parent
SAMPLES = HERE.parents[1] / "sample_data"

CASES: dict[str, list[str]] = {
    "allan_parquet": ["allan", str(SAMPLES / "still_imu.parquet"), "--jobs", "1"],
    "allan_mcap": ["allan", str(SAMPLES / "still_5min.mcap"), "--jobs", "1"],
    "allan_bag_modified": [
        "allan",
        str(SAMPLES / "still_5min.bag"),
        "--estimator",
        "modified",
        "--jobs",
        "1",
    ],
    "allan_csv_slopes": ["allan", str(SAMPLES / "short_still.csv"), "--fit", "slopes"],
    "allan_ros2": ["allan", str(SAMPLES / "still_1min_ros2"), "--jobs", "1"],
    "spec_datasheet": [
        "spec",
        "--arw",
        "0.2 deg/sqrt(h)",
        "--bias-instability",
        "3 deg/h",
        "--vrw",
        "0.03 m/s/sqrt(h)",
        "--rate",
        "200",
    ],
    "psd_mcap": ["psd", str(SAMPLES / "still_5min.mcap")],
    "drift_mtx": ["drift", "--preset", "MTx", "--duration", "60", "--runs", "200"],
}


def _portable(doc: Any) -> Any:
    """The document without what differs between checkouts and versions."""
    if isinstance(doc, dict):
        return {
            k: _portable(v) for k, v in doc.items()
            if k not in ("imuchar_version", "version")
        }  # fmt: skip
    if isinstance(doc, list):
        return [_portable(v) for v in doc]
    if isinstance(doc, str) and str(SAMPLES) in doc:
        return doc.replace(str(SAMPLES), "sample_data")
    return doc


def run_case(runner: CliRunner, args: list[str], out: Path) -> str:
    """Run one command with ``--json out`` and return the portable document as text."""
    result = runner.invoke(cli, [*args, "--json", str(out)])
    assert result.exit_code == 0, result.output
    text = json.dumps(_portable(json.loads(out.read_text())), indent=1, sort_keys=True) + "\n"
    out.write_text(text)
    return text


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_json_output_is_what_it_was(name: str, tmp_path: Path) -> None:
    golden = HERE / f"{name}.json"
    got = run_case(CliRunner(), CASES[name], tmp_path / f"{name}.json")
    assert json.loads(got) == json.loads(golden.read_text()), (
        f"{name}: the output changed; if that is meant, rerun tests/golden/make_golden.py"
    )
