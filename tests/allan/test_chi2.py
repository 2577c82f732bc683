"""Tests of imuchar.allan.chi2: chi-squared quantiles without scipy.special.

Oracles: scipy.stats.chi2.ppf and scipy.special.gammainc (used here only as oracles) where
they are accurate; quantiles solved in mpmath where scipy's are not (nu >= 1e5 with q < 3.5e-6,
where gammaincinv errs by up to 1e-5); closed forms (nu = 2: -2 ln(1 - q); nu = 1: the squared
normal quantile of statistics.NormalDist; even nu: the finite Poisson sum for Q); printed
chi-squared tables; and the module's methods against one another where two of them apply.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path
from statistics import NormalDist

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy import special, stats

from imuchar.allan import chi2
from imuchar.allan.chi2 import chi2_quantile
from imuchar.errors import InputError

EPS = 2.0**-52
TINY = float(np.finfo(np.float64).tiny)  # smallest normal float64, 2.2e-308
REPO = Path(__file__).resolve().parents[2]

GRID_NU = np.logspace(-3.0, 9.0, 49)
LOW_Q = [1e-10, 1e-7, 1e-4, 1e-2, 0.025, 0.1585, 0.3, 0.5]
GRID_Q = np.array([*LOW_Q, 0.7, 0.8415, 0.975, 0.99, 1.0 - 1e-4, 1.0 - 1e-7, 1.0 - 1e-10])


def scipy_is_off(q: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Where scipy 1.17's gammaincinv errs by more than 1e-12 (see test_matches_mpmath...)."""
    return (nu >= 1e5) & (q < 3.5e-6)


def test_matches_scipy_over_the_range_the_callers_use() -> None:
    """nu from 0.5 to 1e7 (the EDF of a long record's shortest tau), q from 1e-6 to 1 - 1e-6."""
    nu = np.concatenate(
        [np.logspace(math.log10(0.5), 7.0, 71), [1, 2, 3, 5, 10, 99.9, 100, 100.1, 199.9, 200.1]]
    )
    tail = np.logspace(-6.0, math.log10(0.5), 25)
    q, nu = np.meshgrid(np.concatenate([tail, 1.0 - tail, [0.6827, 0.95, 0.999]]), nu)
    ours = chi2_quantile(q, nu)
    ref = stats.chi2.ppf(q, nu)
    fine = ~scipy_is_off(q, nu)
    rel = np.abs(ours[fine] / ref[fine] - 1.0)
    # The target was 1e-10; 1e-14 is what is measured, scipy's own error up to 1.2e-13.
    assert rel.max() <= 2e-13, (rel.max(), q[fine][rel.argmax()], nu[fine][rel.argmax()])


def test_matches_scipy_on_a_wide_grid() -> None:
    q, nu = np.meshgrid(GRID_Q, GRID_NU, indexing="ij")
    ours = chi2_quantile(q, nu)
    ref = 2.0 * special.gammaincinv(0.5 * nu, q)
    normal = (ref >= TINY) & ~scipy_is_off(q, nu)
    rel = np.abs(ours[normal] / ref[normal] - 1.0)
    # Below nu = 0.5 the rounding of math.lgamma and of 1 - P come to 1e-12 (and scipy's
    # error to 3.5e-13 at nu = 3e-3).
    bound = np.where(nu[normal] >= 0.5, 2e-13, 3e-12)
    assert np.all(rel <= bound), (rel.max(), q[normal][rel.argmax()], nu[normal][rel.argmax()])
    # Quantiles below the smallest normal float (tiny nu, q not close to 1): within 1e-12 of
    # that number, and 0 where scipy's is 0.
    below = ref < TINY
    assert below.sum() > 20
    np.testing.assert_allclose(ours[below], ref[below], rtol=0.0, atol=1e-12 * TINY)


def test_grid_covers_every_method() -> None:
    """The grids above reach the series, the continued fraction and the quadrature."""
    seen: set[str] = set()
    names = ("_series", "_continued_fraction", "_quadrature")
    originals = {name: getattr(chi2, name) for name in names}

    def spy(name: str):  # type: ignore[no-untyped-def]
        def method(*args):  # type: ignore[no-untyped-def]
            seen.add(name)
            return originals[name](*args)

        return method

    try:
        for name in names:
            setattr(chi2, name, spy(name))
        q, nu = np.meshgrid(GRID_Q, GRID_NU, indexing="ij")
        chi2_quantile(q, nu)
    finally:
        for name, original in originals.items():
            setattr(chi2, name, original)
    assert seen == set(names)


@pytest.mark.parametrize("a", [100.0, 100.5, 150.0, 1e3, 4e4])
def test_the_quadrature_agrees_with_the_series_and_the_fraction(a: float) -> None:
    """From a = 100 the quadrature; the series (lower tail) and the continued fraction (upper)
    still apply there, one at a time: gamma(a, x) and Gamma(a, x) over x^(a-1) e^-x."""
    root = math.sqrt(a)
    low = a - root * np.array([9.0, 5.0, 2.0, 1.0, 0.2]) - 1.0
    high = a + root * np.array([0.2, 1.0, 2.0, 5.0, 20.0]) + 1.0
    series = low * chi2._series(np.full(5, a), low) / a
    np.testing.assert_allclose(
        chi2._quadrature(np.full(5, a), low, np.zeros(5, bool)), series, rtol=2e-13
    )
    fraction = high * chi2._continued_fraction(np.full(5, a), high)
    np.testing.assert_allclose(
        chi2._quadrature(np.full(5, a), high, np.ones(5, bool)), fraction, rtol=2e-13
    )


def test_gauss_legendre_integrates_polynomials_of_degree_63() -> None:
    nodes, weights = chi2._gauss_legendre()
    assert nodes.size == 32 and np.all((nodes > 0.0) & (nodes < 1.0))
    k = np.arange(64)
    np.testing.assert_allclose(nodes[None, :] ** k[:, None] @ weights, 1.0 / (k + 1.0), rtol=1e-14)


# (a = nu / 2, q, x) with P(a, x) = q, solved by Newton's method on ln P or ln Q in mpmath at
# 32 significant digits (the last rows at 60), P from its series (DLMF 8.7.1) summed to 1e-37
# (Q = 1 - P there), a on the grid 5e-4 * 10^(k/3): where scipy errs (large nu, small q),
# where the quantile is subnormal, and at nu = 1e-3 near q = 1, where scipy's error reaches
# 1e-12.
MPMATH = [
    (0.0004999999999999999, 0.7, "8.8222021185523590236e-311"),
    (0.0004999999999999999, 0.9, "1.7159943495840966419e-92"),
    (0.0004999999999999999, 0.975, "5.7375749515988087965e-23"),
    (0.0004999999999999999, 0.999, "0.082315823067185850404"),
    (0.004999999999999999, 0.025, "2.1832415351366220983e-321"),
    (499999.99999999994, 1e-300, "474258.90814988064812"),
    (499999.99999999994, 1e-100, "485107.54278758639703"),
    (499999.99999999994, 1e-30, "491937.12885925150476"),
    (499999.99999999994, 1e-10, "495514.99988714169012"),
    (499999.99999999994, 1e-06, "496646.01686869561672"),
    (1077217.3450159389, 1e-300, "1039222.306066214107"),
    (1077217.3450159389, 1e-100, "1055288.0885011211503"),
    (1077217.3450159389, 1e-30, "1065362.3754670422059"),
    (1077217.3450159389, 1e-10, "1070628.1175676682033"),
    (1077217.3450159389, 1e-06, "1072291.0059450161643"),
    (2320794.416806386, 1e-300, "2264812.5375871649012"),
    (2320794.416806386, 1e-100, "2288536.457270027604"),
    (2320794.416806386, 1e-30, "2303373.3938752510585"),
    (2320794.416806386, 1e-10, "2311116.6039130240679"),
    (2320794.416806386, 1e-06, "2313560.1741066612303"),
    (4999999.999999999, 1e-300, "4917616.7069282336161"),
    (4999999.999999999, 1e-100, "4952581.5137622384354"),
    (4999999.999999999, 1e-30, "4974409.1183889918029"),
    (4999999.999999999, 1e-10, "4985788.7622209042311"),
    (4999999.999999999, 1e-06, "4989378.2175458250567"),
    (10772173.450159388, 1e-300, "10651037.948332268745"),
    (10772173.450159388, 1e-100, "10702502.31043260172"),
    (10772173.450159388, 1e-30, "10734590.849426874891"),
    (10772173.450159388, 1e-10, "10751308.053678659722"),
    (10772173.450159388, 1e-06, "10756579.438995294273"),
    (10772173.450159388, 0.01, "10764539.61693129316"),
    (10772173.450159388, 0.5, "10772173.116826055571"),
    (10772173.450159388, 0.99, "10779810.224650410935"),
    (23207944.16806386, 1e-300, "23029928.044328898191"),
    (23207944.16806386, 1e-100, "23105610.57024551928"),
    (23207944.16806386, 1e-30, "23152760.12633857131"),
    (23207944.16806386, 1e-10, "23177311.801650617272"),
    (23207944.16806386, 1e-06, "23185051.923009842634"),
    (23207944.16806386, 0.01, "23196738.545257605612"),
    (23207944.16806386, 0.5, "23207943.834730528295"),
    (23207944.16806386, 0.99, "23219152.732133056968"),
    (49999999.99999999, 1e-300, "49738494.43341691047"),
    (49999999.99999999, 1e-100, "49849724.449969276786"),
    (49999999.99999999, 1e-30, "49918980.573047071695"),
    (49999999.99999999, 1e-10, "49955031.681820943952"),
    (49999999.99999999, 1e-06, "49966395.412430040538"),
    (49999999.99999999, 0.01, "49983551.707074649632"),
    (49999999.99999999, 0.5, "49999999.666666656733"),
    (49999999.99999999, 0.99, "50016451.23418828845"),
    (107721734.50159387, 1e-300, "107337683.11866538227"),
    (107721734.50159387, 1e-100, "107501089.77549985051"),
    (107721734.50159387, 1e-30, "107602793.91306193173"),
    (107721734.50159387, 1e-10, "107655723.88360445201"),
    (107721734.50159387, 1e-06, "107672406.34541732073"),
    (107721734.50159387, 0.01, "107697591.02131268382"),
    (107721734.50159387, 0.5, "107721734.16826054454"),
    (107721734.50159387, 0.99, "107745880.92313802242"),
    # nu = 5e8 and 1e9, solved the same way (28 digits) from a start at our value:
    (500000000.0, 1e-10, "499857769.24842995405"),
    (500000000.0, 1e-06, "499893717.39945119619"),
    (500000000.0, 0.01, "499947982.75077939034"),
    (500000000.0, 0.99, "500052020.1904835701"),
    (250000000.0, 1e-08, "249911276.63379469514"),
    # a from 1e5, where scipy's errors begin, and in the callers' range (60 digits):
    (100000.0, 1e-06, "98504.027065097716518"),
    (100000.0, 3e-06, "98575.120703438747749"),
    (500000.0, 3e-06, "496805.85308150604498"),
    (5000000.0, 3e-06, "4989885.1810927201592"),
    (0.25, 0.5, "0.043673802352873410367"),
    (0.25, 0.99, "2.4338854221970320873"),
    (0.5, 1e-06, "7.8539816339785947205e-13"),
    (50.0, 0.999999, "91.06338855971307163"),
    (50.0, 1e-06, "23.250665357946591483"),
]


def test_matches_mpmath_where_scipy_is_off() -> None:
    for a, q, text in MPMATH:
        ours = float(chi2_quantile(q, 2.0 * a)) / 2.0
        ref = float(text)
        if a >= 0.25:
            # ln x is rounded on the way: 8 ulps times |ln x| (measured: 6).
            bound = 8.0 * EPS * max(1.0, abs(math.log(ref)))
        else:
            bound = 3e-12  # the rounding of math.lgamma and of 1 - P (measured: 1.4e-12)
        assert abs(ours / ref - 1.0) <= bound, (a, q, ours, text)


def test_scipy_is_off_where_said() -> None:
    """The reason for the table above: scipy's gammaincinv at nu = 1e7, q = 1e-6."""
    a, q, text = next(row for row in MPMATH if row[0] > 4e6 and row[1] == 1e-6)
    assert abs(float(special.gammaincinv(a, q)) / float(text) - 1.0) > 1e-9
    assert abs(float(chi2_quantile(q, 2.0 * a)) / (2.0 * float(text)) - 1.0) < 1e-14


def test_two_degrees_of_freedom_is_exponential() -> None:
    # chi2 with 2 degrees of freedom is exponential with mean 2: x = -2 ln(1 - q).
    q = np.concatenate([np.logspace(-300, -1, 300), 1.0 - np.logspace(-1, -15, 100)])
    exact = -2.0 * np.log1p(-q)
    # The documented bound: 8 ulps times max(1, |ln x|) (ln x is rounded on the way).
    bound = 8.0 * EPS * np.maximum(1.0, np.abs(np.log(exact)))
    assert np.all(np.abs(chi2_quantile(q, 2.0) / exact - 1.0) <= bound)


def test_one_degree_of_freedom_is_a_squared_normal() -> None:
    dist = NormalDist()
    for q in [0.1, 0.2, 0.5, 0.6827, 0.9, 0.95, 0.99, 1 - 1e-5, 1 - 1e-10]:
        # z_{(1 + q) / 2} = -z_{(1 - q) / 2}: the lower tail keeps 1 - q exact.
        z = dist.inv_cdf(0.5 * (1.0 - q)) if q > 0.5 else dist.inv_cdf(0.5 * (1.0 + q))
        assert float(chi2_quantile(q, 1.0)) == pytest.approx(z * z, rel=1e-13)


@pytest.mark.parametrize("k", [2, 5, 20, 60])
def test_even_degrees_of_freedom_against_the_poisson_sum(k: int) -> None:
    # nu = 2k: Q(k, x) = e^-x sum_{j < k} x^j / j!, a finite sum (no scipy).
    for q in [1e-8, 0.01, 0.3, 0.5, 0.9, 0.999, 1 - 1e-9]:
        x = float(chi2_quantile(q, 2.0 * k)) / 2.0
        terms = [math.exp(j * math.log(x) - x - math.lgamma(j + 1.0)) for j in range(k)]
        upper = math.fsum(terms)
        # Each term is good to about an ulp of its exponent; kappa = x^k e^-x / (Gamma(k) Q) is
        # the sensitivity of ln Q to ln x, what an error of ours would do.
        kappa = math.exp(k * math.log(x) - x - math.lgamma(k)) / upper
        rounding = 4.0 * EPS * (x + k * abs(math.log(x)) + math.lgamma(k + 1.0) + 1.0)
        assert upper == pytest.approx(1.0 - q, rel=rounding + 4e-15 * kappa)


@pytest.mark.parametrize(
    ("nu", "q", "printed"),
    [  # Chi-squared tables to 3 decimals (e.g. NIST/SEMATECH e-Handbook, section 1.3.6.7.4)
        (1, 0.95, 3.841),
        (2, 0.95, 5.991),
        (5, 0.99, 15.086),
        (10, 0.025, 3.247),
        (10, 0.975, 20.483),
        (30, 0.05, 18.493),
        (100, 0.99, 135.807),
    ],
)
def test_printed_table_values(nu: float, q: float, printed: float) -> None:
    assert float(chi2_quantile(q, nu)) == pytest.approx(printed, abs=5e-4)


def test_exact_limits() -> None:
    nu = np.array([1e-6, 1e-3, 0.5, 1.0, 7.0, 1e3, 1e9])
    assert np.all(chi2_quantile(0.0, nu) == 0.0)
    assert np.all(chi2_quantile(1.0, nu) == np.inf)
    out = chi2_quantile([0.0, 0.5, 1.0], [3.0, 3.0, 3.0])
    assert out[0] == 0.0 and out[2] == np.inf and 0.0 < out[1] < np.inf


def test_broadcasting() -> None:
    q = np.array([[0.025], [0.975]])
    nu = np.array([1.0, 10.0, 1e4])
    out = chi2_quantile(q, nu)
    assert out.shape == (2, 3)
    for i in range(2):
        for j in range(3):
            assert out[i, j] == float(chi2_quantile(float(q[i, 0]), float(nu[j])))
    assert chi2_quantile(0.5, 3.0).shape == ()
    assert chi2_quantile([0.1, 0.9], 4.0).shape == (2,)
    assert chi2_quantile(0.5, []).shape == (0,)
    # q in any order, with repeats: the same as one q at a time, to the bit (each element's
    # steps, sums and fraction end with its own convergence, whatever its company).
    rng = np.random.default_rng(7)
    qs = rng.choice([1e-6, 0.3, 0.5, 0.99], size=400)
    nus = 10.0 ** rng.uniform(-2, 7, size=400)
    one_by_one = [float(chi2_quantile(a, b)) for a, b in zip(qs, nus, strict=True)]
    np.testing.assert_array_equal(chi2_quantile(qs, nus), one_by_one)


def test_inputs_are_not_modified() -> None:
    q = np.array([0.1, 0.5, 0.9])
    nu = np.array([1.0, 20.0, 300.0])
    chi2_quantile(q, nu)
    np.testing.assert_array_equal(q, [0.1, 0.5, 0.9])
    np.testing.assert_array_equal(nu, [1.0, 20.0, 300.0])


@pytest.mark.parametrize("nu", [1e-3, 0.3, 1.0, 2.5, 19.0, 21.0, 800.0, 1e6, 1e9])
def test_monotonic_in_q(nu: float) -> None:
    q = np.concatenate(
        [
            np.logspace(-12, -0.31, 600),
            np.linspace(0.49, 0.51, 50),
            1 - np.logspace(-0.31, -12, 600),
        ]
    )
    x = chi2_quantile(np.sort(q), nu)
    assert np.all(np.diff(x) >= 0.0)
    normal = x[:-1] >= TINY
    assert np.all(np.diff(x)[normal] > 0.0)


@pytest.mark.parametrize("q", [1e-10, 0.01, 0.5, 0.975, 1 - 1e-10])
def test_monotonic_in_nu(q: float) -> None:
    nu = np.logspace(-3, 9, 2000)
    x = chi2_quantile(q, nu)
    assert np.all(np.diff(x) >= 0.0)
    normal = x[:-1] >= TINY
    assert np.all(np.diff(x)[normal] > 0.0)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(
    log_nu=st.floats(min_value=-3.0, max_value=6.0),
    log_tail=st.floats(min_value=-10.0, max_value=math.log10(0.5)),
    upper=st.booleans(),
)
def test_the_quantile_has_the_probability(log_nu: float, log_tail: float, upper: bool) -> None:
    """P(nu / 2, x / 2) = q, checked with scipy.special.gammainc (gammaincc above 1/2)."""
    nu, tail = 10.0**log_nu, 10.0**log_tail
    a = 0.5 * nu
    if upper:
        # scipy's gammaincc errs by up to 1e-6 below Q = 1e-6 at a < 1: stay where it does not.
        assume(a >= 2.5 or tail >= 1e-3)
    q = 1.0 - tail if upper else tail
    x = 0.5 * float(chi2_quantile(q, nu))
    assume(x >= 1e-300)
    value = float(special.gammaincc(a, x) if upper else special.gammainc(a, x))
    # |d ln T / d ln x| = x p(x) / T: what a relative error of x does to T.
    kappa = math.exp(a * math.log(x) - x - float(special.gammaln(a))) / tail
    assert value == pytest.approx(tail, rel=2e-13 + 4e-15 * kappa)


def test_rejects_bad_input() -> None:
    for q in (-0.1, 1.5, math.nan):
        with pytest.raises(InputError, match="probabilities"):
            chi2_quantile(q, 3.0)
    for nu in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(InputError, match="degrees of freedom"):
            chi2_quantile(0.5, [3.0, nu])


def _modules_after(code: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys\nprint(' '.join(sorted(sys.modules)))"],
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO,
    )
    return set(out.stdout.split())


def test_the_module_imports_numpy_and_math_only() -> None:
    modules = _modules_after(
        "import imuchar.allan.chi2 as c\nc.chi2_quantile([0.01, 0.5, 0.99], [0.5, 30.0, 1e5])"
    )
    assert not {m for m in modules if m.split(".")[0] in ("scipy", "statistics", "fractions")}


def test_the_allan_path_does_not_import_scipy_special() -> None:
    modules = _modules_after(
        "import imuchar.analysis, imuchar.render.allan, imuchar.cli.allan, imuchar.fit\n"
        "import imuchar.allan.confidence"
    )
    assert "scipy.special" not in modules


def test_imuchar_allan_run_does_not_import_scipy_special() -> None:
    log = REPO / "sample_data" / "still_imu.parquet"
    run = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "imuchar", "allan", str(log)],
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO,
    )
    imported = {line.rsplit("|", 1)[-1].strip() for line in run.stderr.splitlines() if "|" in line}
    assert "imuchar.allan.chi2" in imported
    assert "scipy.special" not in imported
