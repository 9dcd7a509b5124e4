"""Behaviour shared by all tyre models: broadcasting, symmetry, mirroring, finiteness."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cornerlab.tyre import (
    LinearTyre,
    MagicFormulaTyre,
    SimpleMagicFormulaTyre,
    TyreForces,
    TyreModel,
)
from tests.tyre.conftest import (
    ALL_EXAMPLE_TIR,
    MF52_EXAMPLE_TIR,
    MF61_EXAMPLE_TIR,
    MF61_REFERENCE_TIR,
    SEDAN_REFERENCE_TIR,
    symmetric_mf61,
)

FIELDS = ("fx", "fy", "mz", "my", "mx")


def simple_mf() -> SimpleMagicFormulaTyre:
    return SimpleMagicFormulaTyre(
        nominal_load=4000.0, mu_x=1.5, mu_y=1.4, load_sensitivity=-0.12,
        cornering_stiffness=80000.0, longitudinal_stiffness=100000.0, camber_stiffness=4000.0,
        curvature_factor_x=0.3, curvature_factor_y=-0.5,
    )  # fmt: skip


MODELS: dict[str, Callable[[], TyreModel]] = {
    "linear": lambda: LinearTyre(80000.0, 100000.0, 3000.0),
    "simple_mf": simple_mf,
    "mf61": lambda: MagicFormulaTyre.from_file(MF61_REFERENCE_TIR),
    "mf61_right": lambda: MagicFormulaTyre.from_file(MF61_EXAMPLE_TIR),
    "mf52": lambda: MagicFormulaTyre.from_file(MF52_EXAMPLE_TIR),
    "pac2002": lambda: MagicFormulaTyre.from_file(SEDAN_REFERENCE_TIR),
    "mf61_mode111": lambda: MagicFormulaTyre.from_file(MF61_EXAMPLE_TIR, use_mode=111),
}


def test_every_model_satisfies_the_protocol() -> None:
    for make in MODELS.values():
        assert isinstance(make(), TyreModel)


@pytest.mark.parametrize("name", MODELS)
@pytest.mark.parametrize("shape", [(), (12,), (3, 4)])
def test_vectorised_equals_scalar_calls(name: str, shape: tuple[int, ...]) -> None:
    tyre = MODELS[name]()
    rng = np.random.default_rng(7)
    size = int(np.prod(shape))
    fz = rng.uniform(-500.0, 9000.0, size).reshape(shape)  # includes lifted wheels
    kappa = rng.uniform(-0.3, 0.3, size).reshape(shape)
    alpha = rng.uniform(-0.25, 0.25, size).reshape(shape)
    gamma = rng.uniform(-0.08, 0.08, size).reshape(shape)
    speed = rng.uniform(0.5, 60.0, size).reshape(shape)
    for side in ("left", "right"):
        out = tyre.forces(fz, kappa, alpha, gamma, speed=speed, side=side)  # type: ignore[arg-type]
        for field in FIELDS:
            assert getattr(out, field).shape == shape
        for index in np.ndindex(*shape):
            one = tyre.forces(
                float(fz[index]), float(kappa[index]), float(alpha[index]), float(gamma[index]),
                speed=float(speed[index]), side=side,  # type: ignore[arg-type]
            )  # fmt: skip
            for field in FIELDS:
                # Same arithmetic elementwise: equal to a few ulps (1e-12 relative).
                np.testing.assert_allclose(
                    getattr(out, field)[index], getattr(one, field), rtol=1e-12, atol=1e-9
                )


def test_broadcasting_of_mixed_shapes() -> None:
    tyre = MODELS["mf61"]()
    out = tyre.forces(np.array([[3000.0], [6000.0]]), 0.0, np.linspace(-0.1, 0.1, 5), 0.0)
    assert out.fy.shape == (2, 5)
    # Fy grows with load at the same slip angle (far below saturation at 0.1 rad).
    assert np.all(np.abs(out.fy[1, [0, -1]]) > np.abs(out.fy[0, [0, -1]]))


@pytest.mark.parametrize("name", MODELS)
def test_lifted_wheel_gives_exact_zeros(name: str) -> None:
    out = MODELS[name]().forces(np.array([0.0, -10.0, -1e6]), 0.2, 0.1, 0.05, speed=20.0)
    for field in FIELDS:
        assert np.array_equal(getattr(out, field), np.zeros(3)), field


@pytest.mark.parametrize("name", MODELS)
def test_moments_false_keeps_forces_and_zeroes_mz_mx(name: str) -> None:
    tyre = MODELS[name]()
    args = (np.array([2000.0, 6000.0]), np.array([0.1, -0.05]), np.array([0.05, -0.12]), 0.03)
    full = tyre.forces(*args, speed=25.0)
    lean = tyre.forces(*args, speed=25.0, moments=False)
    for field in ("fx", "fy", "my"):
        assert np.array_equal(getattr(full, field), getattr(lean, field))
    assert np.array_equal(lean.mz, np.zeros(2)) and np.array_equal(lean.mx, np.zeros(2))


def mirrored(out: TyreForces) -> tuple[np.ndarray, ...]:
    return out.fx, -out.fy, -out.mz, out.my, -out.mx


@pytest.mark.parametrize("name", MODELS)
def test_mirroring_is_exact(name: str) -> None:
    # SPEC §2: the other side's wheel uses Fy(a, k, g) -> -Fy(-a, k, -g), Mz and Mx likewise,
    # Fx and My unchanged; exact (bit-for-bit) because it is the same arithmetic.
    tyre = MODELS[name]()
    rng = np.random.default_rng(3)
    fz, kappa = rng.uniform(500, 8000, 50), rng.uniform(-0.3, 0.3, 50)
    alpha, gamma = rng.uniform(-0.3, 0.3, 50), rng.uniform(-0.1, 0.1, 50)
    right = tyre.forces(fz, kappa, alpha, gamma, side="right")
    left_image = tyre.forces(fz, kappa, -alpha, -gamma, side="left")
    for got, expected in zip(
        (right.fx, right.fy, right.mz, right.my, right.mx), mirrored(left_image), strict=True
    ):
        assert np.array_equal(got, expected)


def test_right_sample_file_mirrors_the_left_canonical_file() -> None:
    # Same coefficients, TYRESIDE RIGHT vs LEFT: the right file on the right equals the left file
    # on the left; a symmetric car (ply steer PHY1 != 0 included) has opposite Fy on its sides.
    left_file = MagicFormulaTyre.from_file(MF61_REFERENCE_TIR)
    right_file = MagicFormulaTyre.from_file(MF61_EXAMPLE_TIR)
    args = (5000.0, np.linspace(-0.2, 0.2, 9), np.linspace(-0.2, 0.2, 9), 0.04)
    a = left_file.forces(*args, side="left")
    b = right_file.forces(*args, side="right")
    assert np.array_equal(a.fy, b.fy) and np.array_equal(a.mz, b.mz)
    fz, kappa, alpha, gamma = args
    on_right = left_file.forces(fz, kappa, -alpha, -gamma, side="right")
    assert np.array_equal(on_right.fy, -a.fy)


alpha_strategy = st.floats(-1.5, 1.5)
kappa_strategy = st.floats(-1.0, 1.0)


@settings(max_examples=60, deadline=None)
@given(
    fz=st.floats(100.0, 12000.0), alpha=alpha_strategy, kappa=kappa_strategy,
    speed=st.floats(1.0, 80.0),
)  # fmt: skip
def test_symmetric_tyre_is_odd_in_alpha(
    fz: float, alpha: float, kappa: float, speed: float
) -> None:
    # With the asymmetry coefficients zeroed and no camber: Fy, Mz, Mx odd in alpha; Fx and My
    # even. Tolerance: 1e-9 of the force scale (round-off of the same expressions).
    tyre = SYMMETRIC
    plus = tyre.forces(fz, kappa, alpha, 0.0, speed=speed)
    minus = tyre.forces(fz, kappa, -alpha, 0.0, speed=speed)
    scale = 1e-9 * fz
    assert abs(plus.fy + minus.fy) <= scale
    assert abs(plus.mz + minus.mz) <= scale
    assert abs(plus.mx + minus.mx) <= scale
    assert abs(plus.fx - minus.fx) <= scale
    assert abs(plus.my - minus.my) <= scale


SYMMETRIC = symmetric_mf61()


def test_sample_tyre_is_not_symmetric() -> None:
    # Counter-check of the test above: the real file has ply steer, so Fy(0) != 0.
    assert abs(float(MODELS["mf61"]().forces(6752.0, 0.0, 0.0, 0.0).fy)) > 10.0
    assert float(SYMMETRIC.forces(6752.0, 0.0, 0.0, 0.0).fy) == 0.0


FINITE_MODELS = [MagicFormulaTyre.from_file(p) for p in ALL_EXAMPLE_TIR] + [
    MagicFormulaTyre.from_file(p, use_mode=111) for p in ALL_EXAMPLE_TIR
] + [MODELS["simple_mf"](), MODELS["linear"]()]  # fmt: skip


@settings(max_examples=150, deadline=None)
@given(
    load_factor=st.floats(0.0, 5.0),
    alpha=st.floats(-1.5707, 1.5707),
    kappa=st.floats(-3.0, 3.0),
    gamma=st.floats(-0.499, 0.499),
    pressure_factor=st.floats(0.3, 2.0),
    speed=st.floats(0.0, 120.0),
)
def test_forces_finite_over_the_whole_input_range(
    load_factor: float, alpha: float, kappa: float, gamma: float, pressure_factor: float,
    speed: float,
) -> None:  # fmt: skip
    for tyre in FINITE_MODELS:
        nominal = getattr(tyre, "nominal_load", 4000.0)
        pressure = getattr(tyre, "inflation_pressure", 2e5) * pressure_factor
        with np.errstate(invalid="raise", divide="raise"):
            out = tyre.forces(
                load_factor * nominal, kappa, alpha, gamma, pressure=pressure, speed=speed
            )
        for field in FIELDS:
            assert np.isfinite(getattr(out, field)), (tyre, field)


def test_bad_side_speed_and_pressure_are_rejected() -> None:
    tyre = MODELS["mf61"]()
    with pytest.raises(ValueError, match="side must be 'left' or 'right'"):
        tyre.forces(4000.0, 0.0, 0.0, 0.0, side="middle")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="speed must be >= 0"):
        tyre.forces(4000.0, 0.0, 0.0, 0.0, speed=-1.0)
    with pytest.raises(ValueError, match="pressure must be > 0"):
        tyre.forces(4000.0, 0.0, 0.0, 0.0, pressure=0.0)
    with pytest.raises(ValueError, match="side must be"):
        LinearTyre(1.0, 1.0).forces(1.0, 0.0, 0.0, 0.0, side="up")  # type: ignore[arg-type]
