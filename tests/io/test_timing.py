"""Tests of imuchar.io.timing (and its notices): sorting, duplicates, gaps and the nominal rate."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from imuchar.cli.names import flag_names
from imuchar.errors import InputError, LogError
from imuchar.io.timing import (
    analyse_time,
    analyse_time_ns,
    ns_to_s,
    uniform_time,
)
from imuchar.io.timing_notices import timing_warnings
from imuchar.notices import Option, say

RATE_HZ = 100.0


def regular(n: int, rate_hz: float = RATE_HZ) -> np.ndarray:
    return np.arange(n, dtype=np.float64) / rate_hz


def test_regular_stamps_give_rate_and_no_changes() -> None:
    t = regular(1000) + 12.5
    a = analyse_time(t)
    assert a.timing.rate_hz == pytest.approx(RATE_HZ, rel=1e-9)
    assert a.timing.period_s == pytest.approx(0.01, rel=1e-9)
    assert a.timing.n_samples == 1000
    assert a.timing.duration_s == pytest.approx(9.99)
    assert (a.timing.n_out_of_order, a.timing.n_duplicates, a.timing.gaps) == (0, 0, ())
    assert a.timing.rate_from == "timestamps"
    assert not a.reordered
    samples = np.ones((1000, 3))
    assert a.take(samples) is samples
    np.testing.assert_array_equal(a.keep, np.arange(1000))
    assert timing_warnings(a.timing) == ()


def test_out_of_order_stamps_are_counted_and_sorted() -> None:
    t = np.array([0.00, 0.02, 0.01, 0.03, 0.05, 0.04, 0.06])
    before = t.copy()
    a = analyse_time(t)
    assert a.timing.n_out_of_order == 2
    assert a.timing.n_duplicates == 0
    np.testing.assert_array_equal(a.keep, [0, 2, 1, 3, 5, 4, 6])
    np.testing.assert_array_equal(a.time_s, np.sort(t))
    np.testing.assert_array_equal(t, before)  # the input is not modified
    assert a.reordered
    np.testing.assert_array_equal(a.take(np.arange(7)), [0, 2, 1, 3, 5, 4, 6])
    (sorted_,) = timing_warnings(a.timing)
    assert (sorted_.code, sorted_.fields["count"]) == ("time.sorted", 2)
    assert str(sorted_) == "sorted the samples by time: 2 time stamps went back in time"


def test_duplicated_stamps_are_dropped_keeping_the_first() -> None:
    t = np.array([0.00, 0.01, 0.01, 0.02, 0.03, 0.03, 0.03, 0.04])
    a = analyse_time(t)
    assert a.timing.n_duplicates == 3
    assert a.timing.n_out_of_order == 0
    assert a.timing.n_samples == 5
    np.testing.assert_array_equal(a.keep, [0, 1, 3, 4, 7])
    np.testing.assert_array_equal(a.time_s, [0.00, 0.01, 0.02, 0.03, 0.04])
    (dropped,) = timing_warnings(a.timing)
    assert (dropped.code, dropped.fields["count"]) == ("time.duplicates", 3)
    assert str(dropped) == "dropped 3 samples that repeated the time stamp before them"


def test_duplicate_that_is_also_out_of_order() -> None:
    a = analyse_time([0.00, 0.02, 0.01, 0.02, 0.03])
    assert (a.timing.n_out_of_order, a.timing.n_duplicates) == (1, 1)
    np.testing.assert_array_equal(a.keep, [0, 2, 1, 4])


def test_gaps_are_found_with_position_length_and_missing_count() -> None:
    full = regular(200)
    kept = np.concatenate([full[:40], full[50:120], full[124:]])  # 10 then 4 missing
    a = analyse_time(kept)
    gaps = a.timing.gaps
    assert len(gaps) == 2
    assert gaps[0].index == 40
    assert gaps[0].start_s == pytest.approx(0.39)
    assert gaps[0].length_s == pytest.approx(0.11)
    assert gaps[0].missing == 10
    assert gaps[1].index == 110
    assert gaps[1].start_s == pytest.approx(1.19)
    assert gaps[1].missing == 4
    assert a.timing.missing == 14
    assert a.timing.rate_hz == pytest.approx(RATE_HZ)
    (gaps_,) = timing_warnings(a.timing)
    assert gaps_.code == "time.gaps" and (gaps_.fields["count"], gaps_.fields["missing"]) == (2, 14)
    line = str(gaps_)
    assert line.startswith("2 gaps in the time stamps, 14 samples missing in total")
    assert "0.11 s (10 samples)" in line


def test_gap_threshold_is_three_nominal_periods() -> None:
    three = np.concatenate([regular(20), regular(20)[-1] + 0.03 + regular(20)])
    assert analyse_time(three).timing.gaps == ()
    four = np.concatenate([regular(20), regular(20)[-1] + 0.04 + regular(20)])
    (gap,) = analyse_time(four).timing.gaps
    assert (gap.index, gap.missing) == (20, 3)


def test_integer_like_input_is_read_as_float_seconds() -> None:
    a = analyse_time([0, 1, 2, 3])
    assert a.time_s.dtype == np.float64
    assert a.timing.rate_hz == 1.0


@pytest.mark.parametrize(
    ("stamps", "words"),
    [
        ([5.0, 5.0, 5.0], "all 3 stamps equal 5.0"),
        ([5.0], "a single time stamp"),
        ([], "no time stamp"),
    ],
)
def test_time_that_never_advances_is_an_error(stamps: list[float], words: str) -> None:
    hint = say("pass {option} to use another column", option=Option("time_column", "NAME", True))
    with pytest.raises(LogError, match=r"time never advances in log\.csv column 't'") as info:
        analyse_time(stamps, label="log.csv column 't'", hint=hint)
    assert words in str(info.value)
    assert str(info.value).endswith("; pass time_column=NAME to use another column")
    assert info.value.render(flag_names()).endswith(
        "; pass --time-column NAME to use another column"
    )
    # a hint's fields are its own, beside the message's (a label that says {option} is text)
    with pytest.raises(LogError) as info:
        analyse_time([1.0], label="{option}", hint=say("try {label}", label=Option("time", "log")))
    assert (
        str(info.value)
        == "time never advances in {option}: a single time stamp (1.0); try time='log'"
    )
    with pytest.raises(LogError) as info:
        analyse_time([1.0], label="x", hint="use {braces} as they are")
    assert str(info.value).endswith("; use {braces} as they are")


def test_non_finite_stamps_are_an_error() -> None:
    with pytest.raises(LogError, match=r"2 time stamps are NaN or infinite \(first at index 1"):
        analyse_time([0.0, np.nan, 0.2, np.inf])


def test_bad_shapes_and_factors_are_input_errors() -> None:
    with pytest.raises(InputError, match="one-dimensional"):
        analyse_time(np.zeros((3, 2)))
    with pytest.raises(InputError, match="gap_factor"):
        analyse_time(regular(10), gap_factor=0.5)


def test_uniform_time_comes_from_the_rate() -> None:
    a = uniform_time(5, 200.0)
    np.testing.assert_array_equal(a.time_s, np.arange(5) / 200.0)
    assert a.timing.rate_from == "option"
    assert a.timing.rate_hz == 200.0
    assert a.timing.period_s == 0.005
    assert a.timing.duration_s == pytest.approx(0.02)
    with pytest.raises(InputError, match="positive number of Hz"):
        uniform_time(5, -1.0)
    with pytest.raises(LogError, match=r"never advances in x\.csv"):
        uniform_time(1, 100.0, label="x.csv")


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(min_value=2, max_value=60),
    seed=st.integers(min_value=0, max_value=2**32 - 1),
    n_dup=st.integers(min_value=0, max_value=10),
)
def test_property_kept_stamps_are_the_sorted_unique_stamps(n: int, seed: int, n_dup: int) -> None:
    rng = np.random.default_rng(seed)
    unique = np.cumsum(rng.uniform(0.5, 1.5, n)) * 1e-3
    stamps = np.concatenate([unique, rng.choice(unique, n_dup)])
    rng.shuffle(stamps)
    a = analyse_time(stamps)
    np.testing.assert_array_equal(a.time_s, np.unique(stamps))
    np.testing.assert_array_equal(stamps[a.keep], a.time_s)
    assert a.timing.n_duplicates == stamps.size - np.unique(stamps).size
    assert a.timing.n_out_of_order == int(np.count_nonzero(np.diff(stamps) < 0))
    assert a.timing.n_samples == n
    assert np.all(np.diff(a.time_s) > 0)


def test_nanosecond_analysis_is_exact_for_epoch_stamps() -> None:
    ns = 1_700_000_000_000_000_000 + 2_500_000 * np.arange(1000, dtype=np.int64)  # 400 Hz
    ns = np.concatenate([ns[:500], ns[499:500], ns[510:]])  # a repeat, then 10 samples missing
    a = analyse_time_ns(ns)
    assert a.timing.rate_hz == 400.0  # float64 seconds would give 399.99...
    assert a.timing.period_s == 0.0025
    assert a.timing.n_duplicates == 1
    (gap,) = a.timing.gaps
    assert (gap.index, gap.missing, gap.length_s) == (500, 10, 0.0275)
    np.testing.assert_array_equal(a.time_s, ns_to_s(ns[a.keep]))
    assert analyse_time(ns_to_s(ns)).timing.rate_hz != 400.0
    with pytest.raises(InputError, match="must be integers"):
        analyse_time_ns(np.array([0.0, 1.0]))
    with pytest.raises(LogError, match="all 2 stamps equal 7 ns"):
        analyse_time_ns([7, 7])


def test_ns_to_s_rounds_once() -> None:
    ns = np.array([1_700_000_000_123_456_789, -1_500_000_001, 0, 999_999_999], dtype=np.int64)
    expected = [float(Fraction(int(v), 10**9)) for v in ns]
    assert ns_to_s(ns).tolist() == expected
