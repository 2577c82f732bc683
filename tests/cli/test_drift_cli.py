"""``imuchar drift``: wiring, the printed figures, outputs, and the messages of bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib.image
import pytest
from click.testing import CliRunner, Result

from imuchar.cli.main import cli
from imuchar.drift.sources import GM_ADEV_PEAK
from imuchar.units import DEG, HOUR, SQRT_HOUR, STANDARD_GRAVITY


def _run(*args: str) -> Result:
    return CliRunner().invoke(cli, ["drift", *args])


def _row(stdout: str, t: str) -> list[str]:
    """The cells of the table row of time ``t``: rms, p95 of attitude, velocity, horizontal,
    vertical."""
    for line in stdout.splitlines():
        cells = line.replace("|", " ").split()
        if cells and cells[0] == t and len(cells) == 9:
            return cells[1:]
    raise AssertionError(f"no row {t} in\n{stdout}")


def test_woodman_example_prints_3_85_m() -> None:
    """0.05 deg of tilt: g sin(0.05 deg) = 0.00856 m/s^2 on the horizontal, and after 30 s
    1/2 a t^2 = 3.85 m (Woodman 2007; the lecture's 7.7 m is a t^2)."""
    result = _run("--tilt", "0.05 deg", "--duration", "30", "--runs", "20")
    assert result.exit_code == 0, result.output
    a = STANDARD_GRAVITY * math.sin(math.radians(0.05))
    assert f"{a:.3g}" == "0.00856" and round(a, 4) == 0.0086
    assert "g sin(tilt) = 0.00856 m/s^2" in result.stdout
    assert f"{0.5 * a * 30**2:.3g}" == "3.85"
    horizontal = _row(result.stdout, "30")[4:6]
    assert horizontal == ["3.85", "3.85"]
    assert _row(result.stdout, "10")[4] == f"{0.5 * a * 10**2:.3g}" == "0.428"
    assert "initial tilt" in result.stdout and "100 %" in result.stdout


def test_mtx_preset_for_60_s() -> None:
    """Of the order of the 152.67 m the lecture measured on a still MTx, gyro white noise
    through tilt dominant."""
    result = _run("--preset", "MTx", "--duration", "60")
    assert result.exit_code == 0, result.output
    rms = float(_row(result.stdout, "60")[4])
    assert 100.0 <= rms <= 150.0
    assert "dominant horizontal error at 60 s: gyro white noise (N) through tilt" in result.stdout
    assert "270 s (the floor tau of preset MTx)" in result.stdout


def test_terms_on_the_command_line_reach_the_sources(tmp_path: Path) -> None:
    out = tmp_path / "drift.json"
    result = _run(
        "--arw", "0.3 deg/sqrt(h)", "--bias-instability", "10 deg/h", "--rrw", "2 deg/h/sqrt(h)",
        "--gyro-bias", "1 deg/h", "--vrw", "0.05 m/s/sqrt(h)", "--accel-bias", "1 mg",
        "--accel-bias-instability", "50 ug", "--accel-rrw", "4 ug/sqrt(s)",
        "--floor-tau", "100", "--accel-floor-tau", "2m", "--duration", "10",
        "--runs", "20", "--json", str(out),
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    doc = json.loads(out.read_text(encoding="utf-8"))
    sources = {s["name"]: s for s in doc["sources"]}
    g = STANDARD_GRAVITY
    assert sources["gyro_N"]["sigma"] == pytest.approx(0.3 * DEG / SQRT_HOUR, rel=1e-12)
    assert sources["gyro_K"]["sigma"] == pytest.approx(2 * DEG / HOUR / SQRT_HOUR, rel=1e-12)
    assert sources["gyro_bias"]["sigma"] == pytest.approx(DEG / HOUR, rel=1e-12)
    # --bias-instability is the Allan floor, as a datasheet's bias stability is read.
    assert sources["gyro_B"]["floor"] == pytest.approx(10 * DEG / HOUR, rel=1e-12)
    assert sources["gyro_B"]["sigma"] == pytest.approx(10 * DEG / HOUR / GM_ADEV_PEAK)
    assert sources["gyro_B"]["correlation_time_s"] == pytest.approx(100.0 / 1.89261783)
    assert sources["accel_B"]["correlation_time_s"] == pytest.approx(120.0 / 1.89261783)
    assert sources["accel_N"]["sigma"] == pytest.approx(0.05 / 60.0, rel=1e-12)
    assert sources["accel_bias"]["sigma"] == pytest.approx(1e-3 * g, rel=1e-12)
    assert sources["accel_B"]["floor"] == pytest.approx(50e-6 * g, rel=1e-12)
    assert sources["accel_K"]["sigma"] == pytest.approx(4e-6 * g, rel=1e-12)
    assert "from the command line: --arw 0.3 deg/sqrt(h)" in " ".join(doc["spec"]["notes"])


def _allan_doc(path: Path) -> Path:
    """A minimal imuchar.allan/1 file: gyro N fitted, gyro K only an upper bound."""
    channel = {
        "name": "gyro_x", "sensor": "gyro",
        "terms": {"Q": None, "N": 1e-3, "B": None, "K": None, "R": None},
        "not_resolved": {"K": {"upper_bound": 1e-5, "reason": "no +1/2 slope"}},
    }  # fmt: skip
    doc = {"schema": "imuchar.allan/1", "source": {"rate_hz": 200.0}, "channels": [channel]}
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def test_allan_spec_leaves_bounds_out_unless_asked(tmp_path: Path) -> None:
    spec = _allan_doc(tmp_path / "allan.json")
    result = _run("--spec", str(spec), "--duration", "10", "--runs", "20")
    assert result.exit_code == 0, result.output
    warnings = result.stderr.splitlines()
    assert len(warnings) == 1 and "gyro K is only an upper bound" in warnings[0]
    assert "--include-bounds" in warnings[0]
    assert "gyro rate random walk" not in result.stdout
    assert "200 Hz" not in result.stdout and "from 0.005 s" in result.stdout  # the file's rate
    included = _run("--spec", str(spec), "--duration", "10", "--runs", "20", "--include-bounds")
    assert included.exit_code == 0 and included.stderr == ""
    assert "gyro rate random walk (K)" in included.stdout


def test_spec_file_and_override(tmp_path: Path) -> None:
    spec = tmp_path / "spec.json"
    doc = {"schema": "imuchar.spec/1", "gyro": {"N": 1e-3}, "accel": {"bias": 0.01}}
    spec.write_text(json.dumps(doc), encoding="utf-8")
    out = tmp_path / "d.json"
    result = _run(
        "--spec", str(spec), "--arw", "2e-3 rad/s/sqrt(Hz)", "--duration", "5", "--runs", "20",
        "--json", str(out),
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    sources = {s["name"]: s["sigma"] for s in json.loads(out.read_text())["sources"]}
    assert sources == {"gyro_N": pytest.approx(2e-3), "accel_bias": pytest.approx(0.01)}


def test_outputs_are_complete(tmp_path: Path) -> None:
    paths = {k: tmp_path / f"drift.{k}" for k in ("json", "csv", "png")}
    result = _run(
        "--preset", "GG5300", "--duration", "2m", "--runs", "20", "--latitude", "52",
        "--json", str(paths["json"]), "--csv", str(paths["csv"]), "--plot", str(paths["png"]),
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    doc = json.loads(paths["json"].read_text(encoding="utf-8"))
    assert doc["schema"] == "imuchar.drift/1" and doc["settings"]["latitude_deg"] == 52.0
    lines = paths["csv"].read_text(encoding="utf-8").splitlines()
    assert len(lines) == 1 + len(doc["t_s"]) and lines[0].startswith("t_s,attitude_deg_rms")
    image = matplotlib.image.imread(paths["png"])
    assert image.shape[0] > 500 and image.shape[1] > 500
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drift.csv", "drift.json", "drift.png"]


@pytest.mark.parametrize("option", ["--json", "--csv", "--plot"])
def test_a_failed_write_leaves_no_partial_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, option: str
) -> None:
    """The disk fills half-way through the write: one line saying so, exit 1, the old file
    as it was and no temporary left."""
    target = tmp_path / ("out.png" if option == "--plot" else "out.txt")
    target.write_text("old", encoding="utf-8")

    def broken_text(self: Path, text: str, encoding: str | None = None) -> int:
        with open(self, "w", encoding=encoding) as handle:
            handle.write(text[: len(text) // 2])
        raise OSError(28, "No space left on device")

    def broken_figure(fig: object, path: str, fmt: str) -> None:
        Path(path).write_bytes(b"\x89PNG half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Path, "write_text", broken_text)
    monkeypatch.setattr("imuchar.plot.drift.save_figure", broken_figure)
    result = _run("--tilt", "1 deg", "--duration", "5", "--runs", "20", option, str(target))
    assert result.exit_code == 1 and "Traceback" not in result.stderr
    assert result.stderr.splitlines()[-1] == (
        f"imuchar: error: no space left on device writing {target}; nothing was written"
    )
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == [target.name]


@pytest.mark.parametrize(
    ("args", "code", "words"),
    [
        (["--tilt", "1 deg", "--duration", "-5"], 2,
         "'--duration': -5: a duration cannot be negative"),
        (["--tilt", "1 deg", "--duration", "0"], 2, "--duration 0: a duration must be > 0"),
        (["--tilt", "1 deg", "--duration", "5 parsecs"], 2, "'--duration': '5 parsecs' is not a"),
        (["--spec", "{tmp}/wrong.json"], 1, "neither imuchar.spec/1 nor imuchar.allan/1"),
        (["--spec", "{tmp}/missing.json"], 1, "no such file"),
        (["--arw", "0.2 deg/h"], 2, "'--arw': 0.2 deg/h is a rate; an ARW needs angle/sqrt(time)"),
        (["--vrw", "3 m"], 2, "'--vrw': 3 m is a length"),
        (["--tilt", "5 m/s"], 2, "'--tilt': 5 m/s is a velocity; an angle needs angle"),
        (["--arw", "0.2"], 2, "has no unit"),
        (["--preset", "MTx", "--spec", "{tmp}/wrong.json"], 2, "not both"),
        (["--preset", "nope"], 2, "--preset nope: no such preset (one of GG5300"),
        ([], 1, "no error source in command line"),
        (["--tilt", "1 deg", "--runs", "5"], 2, "--runs 5"),
        (["--tilt", "1 deg", "--latitude", "100"], 2, "--latitude 100"),
        (["--tilt", "1 deg", "--rate", "0"], 2, "--rate 0"),
        (["--tilt", "1 deg", "--floor-tau", "-3"], 2, "'--floor-tau': -3"),
        (["--tilt", "1 deg", "--plot", "{tmp}/a.jpg"], 1, "unknown format .jpg"),
        (["--tilt", "1 deg", "--json", "{tmp}/no/such/a.json"], 1, "does not exist"),
        (["--tilt", "1 deg", "--csv", "{tmp}"], 1, "it is a folder"),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_and_exit_1_or_2_for_usage(
    tmp_path: Path, args: list[str], code: int, words: str
) -> None:
    (tmp_path / "wrong.json").write_text('{"schema": "imuchar.truth/1"}', encoding="utf-8")
    result = _run(*[a.format(tmp=tmp_path) for a in args])
    assert result.exit_code == code, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("imuchar: error: "), result.stderr
    assert words in lines[0]
    assert "Traceback" not in result.output and result.stdout == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == ["wrong.json"]


def test_usage_errors_exit_2() -> None:
    assert _run("--runs", "many").exit_code == 2
    assert _run("--no-such-option").exit_code == 2


def test_help() -> None:
    result = CliRunner().invoke(cli, ["--help"])
    assert result.exit_code == 0 and "drift" in result.stdout
    result = _run("--help")
    assert result.exit_code == 0
    text = " ".join(result.stdout.split())
    assert "--bias-instability" in text and "--include-bounds" in text and "--latitude" in text


def test_spec_json_and_allan_json_give_the_same_drift(tmp_path: Path) -> None:
    """Issue: imuchar spec r.json --json spec.json lost the floor tau, so the two disagreed."""
    channels = [
        {"name": f"gyro_{a}", "sensor": "gyro",
         "terms": {"Q": None, "N": 1e-4 * (1 + k), "B": 2e-5 * (1 + k), "K": None, "R": None,
                   "floor": 1e-5 * (1 + k), "floor_tau_s": 30.0 * (1 + k)},
         "not_resolved": {"K": {"upper_bound": 1e-5 * (1 + k), "reason": "no +1/2 slope"}}}
        for k, a in enumerate("xyz")
    ] + [
        {"name": "accel_x", "sensor": "accel",
         "terms": {"Q": None, "N": None, "B": 3e-4, "K": None, "R": None, "floor": 2e-4,
                   "floor_tau_s": 50.0},
         "not_resolved": {"N": {"upper_bound": 1e-3, "reason": "no -1/2 slope"}}}
    ]  # fmt: skip
    allan = tmp_path / "r.json"
    allan.write_text(json.dumps({"schema": "imuchar.allan/1", "source": {"rate_hz": 100.0},
                                 "channels": channels}))  # fmt: skip
    spec = tmp_path / "spec.json"
    made = CliRunner().invoke(cli, ["spec", str(allan), "--json", str(spec)])
    assert made.exit_code == 0, made.output
    docs = []
    for source in (allan, spec):
        out = tmp_path / f"drift_{source.stem}.json"
        result = _run(
            "--spec", str(source), "--duration", "100", "--runs", "20", "--json", str(out)
        )
        assert result.exit_code == 0, result.output
        # one warning names every term left out as a bound, and the option that adds them
        (warning,) = result.stderr.splitlines()
        assert warning == (
            f"imuchar: warning: {source}: gyro K and accel N are only upper bounds (not "
            "resolved) and are left out of the prediction; pass --include-bounds to add them at "
            "their bounds"
        )
        assert "at tau = 90 s" in result.stdout  # gyro_z's floor tau, the axis of B
        docs.append(json.loads(out.read_text()))
    for key in ("sources", "curves", "by_source", "left_out"):
        assert docs[0][key] == docs[1][key], key
