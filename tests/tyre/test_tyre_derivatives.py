"""Analytic partials of every tyre model (`forces_and_derivatives`) against finite differences.

The criterion (issue 12): every partial of Fx, Fy, My and Mz with respect to Fz, kappa, alpha and
gamma within a relative 1e-6 of a central finite difference, on every MF 5.2, 6.1 and 6.2 file
in the repository, pure and combined slip, both sides. The difference is the fourth-order
central formula of `finite_difference_derivatives` with h = 1e-5 (1e-5 Fz0 for the load): its
truncation error, h⁴ f⁽⁵⁾, is below 1e-9 relative where the forces vary on slip scales of 0.01
or more, and its round-off, eps |F| / h, ~1e-11 |F| per unit slip; a plain central difference
with h = 1e-5 was found off by 6e-5 at 3 Fz0, where dFy/dkappa has a third derivative of 3e9.

"Relative" is that of `derivative_errors`: |analytic - difference| / max(|difference|, 1e-3 S),
S the larger of the partial's peak on the grid and the quantity's peak per unit of the variable
(per Fz0 for the load): a partial that is nowhere larger than a thousandth of that scale (Fx's
camber partial of a file without camber terms, ~1e-7 N/rad) is judged against that thousandth,
not against the round-off of the difference.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from cornerlab.tyre import (
    LinearTyre,
    MagicFormulaTyre,
    SimpleMagicFormulaTyre,
    TyreDerivatives,
    TyreForces,
    TyreModel,
)
from cornerlab.tyre.checks import derivative_errors, finite_difference_derivatives
from tests.tyre.conftest import ALL_EXAMPLE_TIR, MF61_REFERENCE_TIR

QUANTITIES = ("fx", "fy", "my", "mz")
VARIABLES = ("fz", "kappa", "alpha", "gamma")
RELATIVE = 1e-6


def file_id(path: Path) -> str:
    return f"{path.parent.name}/{path.name}"


def simple_mf(load_sensitivity: float = -0.12) -> SimpleMagicFormulaTyre:
    return SimpleMagicFormulaTyre(
        nominal_load=4000.0, mu_x=1.5, mu_y=1.4, load_sensitivity=load_sensitivity,
        cornering_stiffness=80000.0, longitudinal_stiffness=100000.0, camber_stiffness=4000.0,
        curvature_factor_x=0.3, curvature_factor_y=-0.5,
    )  # fmt: skip


def grid(
    nominal_load: float,
    loads: tuple[float, ...] = (0.3, 0.7, 1.0, 1.4, 2.0),
    kappas: tuple[float, ...] = (0.0, 0.02, -0.02, 0.08, -0.08, 0.25, -0.25),
    alphas: tuple[float, ...] = (0.0, 0.01, -0.01, 0.05, -0.05, 0.15, -0.15, 0.4, -0.4),
    gammas: tuple[float, ...] = (0.01, -0.01, 0.04, -0.04, 0.08, -0.08),
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """All combinations (kappa = 0: pure lateral slip, alpha = 0: pure longitudinal slip).

    gamma = 0 is left out: the |gamma| terms make a kink there (`test_zero_camber_...`)."""
    f, k, a, g = np.meshgrid(np.array(loads) * nominal_load, kappas, alphas, gammas, indexing="ij")
    return f.ravel(), k.ravel(), a.ravel(), g.ravel()


def worst_relative_errors(
    tyre: TyreModel,
    points: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    **options: object,
) -> dict[tuple[str, str], float]:
    """(quantity, variable) -> worst relative difference analytic vs finite difference."""
    return derivative_errors(tyre, *points, **options)


def assert_agree(worst: dict[tuple[str, str], float]) -> None:
    bad = {f"d{q}/d{v}": f"{e:.1e}" for (q, v), e in worst.items() if not e <= RELATIVE}
    assert not bad, bad


@pytest.mark.parametrize("path", ALL_EXAMPLE_TIR, ids=file_id)
@pytest.mark.parametrize("side", ["left", "right"])
def test_mf_partials_match_finite_differences(path: Path, side: str) -> None:
    # Every sample file (MF 5.2: PAC2002, MF-Tyre 5.2; MF 6.1; MF 6.2), default use mode 221,
    # combined slip with camber, at speed, nominal pressure; `right` mirrors a left file and
    # evaluates a right one as written.
    tyre = MagicFormulaTyre.from_file(path)
    assert_agree(worst_relative_errors(tyre, grid(tyre.nominal_load), side=side, speed=20.0))


@pytest.mark.parametrize("path", ALL_EXAMPLE_TIR, ids=file_id)
def test_mf_partials_with_pressure_default_speed_and_without_moments(path: Path) -> None:
    tyre = MagicFormulaTyre.from_file(path)
    points = grid(tyre.nominal_load, loads=(0.5, 1.2), alphas=(0.0, 0.03, -0.2))
    pressure = np.linspace(0.85, 1.15, points[0].size) * tyre.inflation_pressure
    for options in (
        {"pressure": pressure, "speed": 30.0},  # one pressure per element
        {"pressure": 1.1 * tyre.inflation_pressure},  # one given pressure, LONGVL speed
        {"speed": 20.0, "moments": False},  # the solver's call: Mz and its partials are zeros
    ):
        assert_agree(worst_relative_errors(tyre, points, **options))
    _, lean = tyre.forces_and_derivatives(*points, speed=20.0, moments=False)
    assert all(not np.any(getattr(lean.mz, v)) for v in VARIABLES)


@pytest.mark.parametrize("path", ALL_EXAMPLE_TIR, ids=file_id)
@pytest.mark.parametrize("use_mode", [211, 121, 111])
def test_mf_partials_in_every_use_mode(path: Path, use_mode: int) -> None:
    # alpha and gamma as given (x1x) and the limit checks (1xx), inside the file's ranges. Below
    # VXLOW (0.6 m/s) the low-speed model reduces kappa, alpha and the shifts; there alpha is
    # scaled by (V + |tan(alpha)| V) / VXLOW, whose second derivative jumps at alpha = 0, where
    # any central difference is first-order only, so that speed is checked away from alpha = 0.
    tyre = MagicFormulaTyre.from_file(path, use_mode=use_mode)
    points = grid(tyre.nominal_load, loads=(0.5, 1.0, 1.6), kappas=(0.0, 0.05, -0.05, 0.3))
    assert_agree(worst_relative_errors(tyre, points, speed=20.0, side="right"))
    if use_mode < 200:
        slow = grid(tyre.nominal_load, loads=(0.5, 1.2), alphas=(0.02, -0.08, 0.3))
        assert_agree(worst_relative_errors(tyre, slow, speed=0.6))


MODELS: dict[str, Callable[[], TyreModel]] = {
    "linear": lambda: LinearTyre(80000.0, 100000.0, 3000.0),
    "simple_mf": simple_mf,
    # Grip floored at 0.1 from 2 Fz0 up (1 - 0.9 dfz): the load partials lose mu's slope there.
    "simple_mf_floored": lambda: simple_mf(load_sensitivity=-0.9),
}


@pytest.mark.parametrize("name", MODELS)
@pytest.mark.parametrize("side", ["left", "right"])
def test_linear_and_simple_partials_match_finite_differences(name: str, side: str) -> None:
    points = grid(4000.0, loads=(0.25, 0.75, 1.5, 2.5, 3.0))  # not at the floor's kink, 2 Fz0
    assert_agree(worst_relative_errors(MODELS[name](), points, side=side))


def test_linear_partials_are_the_stiffnesses() -> None:
    tyre = LinearTyre(80000.0, 100000.0, 3000.0)
    _, d = tyre.forces_and_derivatives(np.array([3000.0, 0.0]), 0.1, 0.05, 0.02)
    # Closed form: dFx/dkappa = C_kappa, dFy/dalpha = -C_alpha, dFy/dgamma = -C_gamma, exactly;
    # zero on the lifted wheel (second element).
    assert d.fx.kappa.tolist() == [100000.0, 0.0]
    assert d.fy.alpha.tolist() == [-80000.0, 0.0]
    assert d.fy.gamma.tolist() == [-3000.0, 0.0]
    assert not np.any(d.fx.alpha) and not np.any(d.fy.kappa) and not np.any(d.fx.fz)


def test_simple_mf_small_slip_partials_are_the_load_scaled_stiffnesses() -> None:
    tyre = simple_mf()
    _, d = tyre.forces_and_derivatives(6000.0, 0.0, 0.0, 0.0)
    # At zero slip dFx/dkappa = K_x = C_kappa0 Fz / Fz0 exactly (h(0) = C), likewise Fy.
    assert float(d.fx.kappa) == pytest.approx(100000.0 * 1.5, rel=1e-14)
    assert float(d.fy.alpha) == pytest.approx(-80000.0 * 1.5, rel=1e-14)
    assert float(d.fy.gamma) == pytest.approx(-4000.0 * 1.5, rel=1e-14)


@settings(max_examples=40, deadline=None)
@given(
    load=st.floats(0.2, 2.5),
    kappa=st.floats(-0.4, 0.4),
    alpha=st.floats(-0.5, 0.5),
    gamma=st.floats(-0.12, 0.12),
    speed=st.floats(2.0, 80.0),
)
def test_mf_force_partials_at_random_points(
    load: float, kappa: float, alpha: float, gamma: float, speed: float
) -> None:
    # The solver's residuals use Fx, Fy and My. gamma within 1e-3 of 0 is the |gamma| kink
    # (tested below); Mz, discontinuous where alpha_r changes sign under combined slip, is
    # covered by the grids above.
    assume(abs(gamma) > 1e-3)
    for tyre in RANDOM_POINT_TYRES:
        points = tuple(np.array([v]) for v in (load * tyre.nominal_load, kappa, alpha, gamma))
        worst = worst_relative_errors(tyre, points, speed=speed)  # type: ignore[arg-type]
        assert_agree({key: e for key, e in worst.items() if key[0] != "mz"})


RANDOM_POINT_TYRES = [
    MagicFormulaTyre.from_file(p)
    for p in ALL_EXAMPLE_TIR
    if p.name in ("MagicFormula52_Parameters.tir", "MagicFormula62_Parameters.tir")
    and p.parent.name == "mfeval"
] + [MagicFormulaTyre.from_file(MF61_REFERENCE_TIR)]


@pytest.mark.parametrize("path", ALL_EXAMPLE_TIR, ids=file_id)
def test_zero_camber_partial_is_the_mean_of_the_one_sided_ones(path: Path) -> None:
    # At gamma = 0 the |gamma| terms (PKY3, QBZ5, QDZ10, QSX14...) have a kink: the partial given
    # is the mean of the two one-sided derivatives, the limit of a central difference. That
    # difference is first-order there, D(h) = s + c h + O(h²), so it is extrapolated:
    # 2 D(h/2) - D(h) = s + O(h²) (h = 2e-5: error ~1e-9 relative, round-off ~1e-10).
    tyre = MagicFormulaTyre.from_file(path)
    fz, kappa, alpha, _ = grid(tyre.nominal_load, gammas=(0.0,))
    zero = np.zeros_like(fz)
    _, analytic = tyre.forces_and_derivatives(fz, kappa, alpha, zero, speed=20.0)

    def central(h: float) -> TyreForces:
        plus = tyre.forces(fz, kappa, alpha, zero + h, speed=20.0)
        minus = tyre.forces(fz, kappa, alpha, zero - h, speed=20.0)
        return TyreForces(*((getattr(plus, q) - getattr(minus, q)) / (2 * h) for q in FIELDS))

    coarse, fine = central(2e-5), central(1e-5)
    values = tyre.forces(fz, kappa, alpha, zero, speed=20.0)
    for quantity in QUANTITIES:
        numeric = 2 * getattr(fine, quantity) - getattr(coarse, quantity)
        a = getattr(analytic, quantity).gamma
        # Same floor as the grids: a thousandth of the partial's peak or of the quantity's peak
        # per radian.
        scale = max(np.max(np.abs(numeric)), np.max(np.abs(getattr(values, quantity))), 1e-300)
        error = np.abs(a - numeric) / np.maximum(np.abs(numeric), 1e-3 * scale)
        assert float(np.max(error)) <= RELATIVE, (quantity, float(np.max(error)))


FIELDS = ("fx", "fy", "mz", "my", "mx")


@pytest.mark.parametrize(
    ("variable", "limit", "beyond"),
    [("fz", "FZMAX", 1.3), ("kappa", "KPUMAX", 1.5), ("alpha", "ALPMAX", 1.05),
     ("gamma", "CAMMAX", 1.4)],
)  # fmt: skip
def test_partials_follow_the_clamped_function(variable: str, limit: str, beyond: float) -> None:
    # Limit-check mode clamps an input to the file's range: past the clamp the force does not
    # change with that input, so its partials are exactly zero, and the other partials are
    # those at the clamp (same effective inputs, same arithmetic: bit for bit).
    mf61 = ALL_EXAMPLE_TIR_BY_NAME["MagicFormula61_Parameters.tir"]
    tyre = MagicFormulaTyre.from_file(mf61, use_mode=111)
    bound = tyre.tir.number(limit)
    point = {"fz": 5000.0, "kappa": 0.05, "alpha": 0.06, "gamma": 0.03}
    past, at = dict(point), dict(point)
    past[variable], at[variable] = beyond * bound, bound
    f_past, d_past = tyre.forces_and_derivatives(**past, speed=20.0)  # type: ignore[arg-type]
    f_at, d_at = tyre.forces_and_derivatives(**at, speed=20.0)  # type: ignore[arg-type]
    numeric = finite_difference_derivatives(tyre, **past, speed=20.0)  # type: ignore[arg-type]
    for quantity in QUANTITIES:
        assert float(getattr(getattr(d_past, quantity), variable)) == 0.0
        assert float(getattr(getattr(numeric, quantity), variable)) == 0.0
        assert getattr(f_past, quantity) == getattr(f_at, quantity)
        for other in VARIABLES:
            if other != variable:
                a_past = getattr(getattr(d_past, quantity), other)
                assert a_past == getattr(getattr(d_at, quantity), other), (quantity, other)


ALL_EXAMPLE_TIR_BY_NAME = {p.name: p for p in ALL_EXAMPLE_TIR if p.parent.name == "mfeval"}

MF52_TIR = ALL_EXAMPLE_TIR_BY_NAME["MagicFormula52_Parameters.tir"]
MF62_TIR = ALL_EXAMPLE_TIR_BY_NAME["MagicFormula62_Parameters.tir"]
ALL_MODELS: dict[str, Callable[[], TyreModel]] = {
    **MODELS,
    "mf61": lambda: MagicFormulaTyre.from_file(MF61_REFERENCE_TIR),
    "mf52": lambda: MagicFormulaTyre.from_file(MF52_TIR),
    "mf62_mode111": lambda: MagicFormulaTyre.from_file(MF62_TIR, use_mode=111),
}


def mirrored_expectation(left: TyreDerivatives) -> dict[str, tuple[np.ndarray, ...]]:
    """The right wheel's partials from the left model at (-alpha, kappa, -gamma):
    Q_R = Q_L for Fx, My and -Q_L for Fy, Mz; d/dalpha and d/dgamma flip with the inputs."""
    out = {}
    for quantity, odd in (("fx", False), ("fy", True), ("my", False), ("mz", True)):
        p = getattr(left, quantity)
        sign = -1.0 if odd else 1.0
        out[quantity] = (sign * p.fz, sign * p.kappa, -sign * p.alpha, -sign * p.gamma)
    return out


@pytest.mark.parametrize("name", ALL_MODELS)
def test_mirrored_partials_are_exact(name: str) -> None:
    # SPEC §2 mirroring, Fy_R(a, k, g) = -Fy_L(-a, k, -g): its partials follow by the chain rule,
    # bit for bit (same arithmetic, signs only).
    tyre = ALL_MODELS[name]()
    rng = np.random.default_rng(11)
    fz, kappa = rng.uniform(500, 8000, 40), rng.uniform(-0.3, 0.3, 40)
    alpha, gamma = rng.uniform(-0.3, 0.3, 40), rng.uniform(-0.1, 0.1, 40)
    _, right = tyre.forces_and_derivatives(fz, kappa, alpha, gamma, side="right", speed=25.0)
    _, left = tyre.forces_and_derivatives(fz, kappa, -alpha, -gamma, side="left", speed=25.0)
    for quantity, expected in mirrored_expectation(left).items():
        p = getattr(right, quantity)
        for got, want in zip((p.fz, p.kappa, p.alpha, p.gamma), expected, strict=True):
            assert np.array_equal(got, want), quantity


@pytest.mark.parametrize("name", ALL_MODELS)
@pytest.mark.parametrize("moments", [True, False])
def test_forces_are_those_of_forces_bit_for_bit(name: str, moments: bool) -> None:
    tyre = ALL_MODELS[name]()
    rng = np.random.default_rng(5)
    args = (rng.uniform(-500, 9000, 60), rng.uniform(-0.4, 0.4, 60), rng.uniform(-0.4, 0.4, 60),
            rng.uniform(-0.1, 0.1, 60))  # fmt: skip
    speed = rng.uniform(0.0, 60.0, 60)  # standstill and low speed included
    for side in ("left", "right"):
        alone = tyre.forces(*args, speed=speed, side=side, moments=moments)  # type: ignore[arg-type]
        both, _ = tyre.forces_and_derivatives(*args, speed=speed, side=side, moments=moments)  # type: ignore[arg-type]
        for field in FIELDS:
            assert np.array_equal(getattr(alone, field), getattr(both, field)), field


@pytest.mark.parametrize("name", ALL_MODELS)
def test_lifted_wheel_partials_are_zero_and_shapes_broadcast(name: str) -> None:
    tyre = ALL_MODELS[name]()
    _, d = tyre.forces_and_derivatives(
        np.array([[0.0], [-10.0], [3000.0]]), 0.1, np.array([0.05, -0.02]), 0.02, speed=20.0
    )
    for quantity in QUANTITIES:
        for variable in VARIABLES:
            values = getattr(getattr(d, quantity), variable)
            assert values.shape == (3, 2)
            assert not np.any(values[:2]), (quantity, variable)  # Fz <= 0: exactly zero
            assert np.all(np.isfinite(values))
    _, scalar = tyre.forces_and_derivatives(3000.0, 0.1, 0.05, 0.02)
    assert scalar.fy.alpha.shape == ()
    assert float(scalar.fy.alpha) == float(d.fy.alpha[2, 0])


def test_rolling_resistance_camber_terms_and_their_partials() -> None:
    # No sample file has My's camber coefficients (QSY5, QSY6 are 0 in all; the evaluation then
    # skips those terms): the MF 6.1 reference file with them set checks the branch that keeps
    # them. A48: My = -R0 Fz0 (B + (QSY5 + QSY6 Fz/Fz0) gamma²) (Fz/Fz0)^QSY7 (p/p0)^QSY8, with
    # B = QSY1 + QSY3 V/V0 + QSY4 (V/V0)^4 here (QSY2 = 0), so the camber terms scale My by
    # exactly 1 + (QSY5 + QSY6 Fz/Fz0) gamma² / B; 1e-12 relative is a few roundings of
    # products of order one.
    text = MF61_REFERENCE_TIR.read_text()
    text = text.replace("QSY5 = 0e0", "QSY5 = 1.5e0").replace("QSY6 = 0e0", "QSY6 = 8e-1")
    tyre = MagicFormulaTyre.from_text(text, source="mf61-with-my-camber")
    c = tyre.coefficients
    assert (c.QSY5, c.QSY6, c.QSY2) == (1.5, 0.8, 0.0)
    assert_agree(worst_relative_errors(tyre, grid(tyre.nominal_load), speed=20.0))

    fz = np.array([0.5, 1.0, 1.7]) * c.FNOMIN
    gamma = np.array([0.03, -0.06, 0.1])
    kappa, alpha = np.full(3, 0.05), np.full(3, 0.02)
    speed = 20.0
    with_camber = tyre.forces(fz, kappa, alpha, gamma, speed=speed, moments=False).my
    # My's Fx term is off (QSY2 = 0), so at gamma = 0 only the camber terms change.
    upright = tyre.forces(fz, kappa, alpha, np.zeros(3), speed=speed, moments=False).my
    v = speed / c.LONGVL
    base = c.QSY1 + c.QSY3 * v + c.QSY4 * v**4
    expected = 1.0 + (c.QSY5 + c.QSY6 * fz / c.FNOMIN) * gamma**2 / base
    np.testing.assert_allclose(with_camber / upright, expected, rtol=1e-12)
