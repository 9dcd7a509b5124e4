"""Physical behaviour of each model: signs, stiffness, saturation, load sensitivity, modes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cornerlab.tyre import LinearTyre, MagicFormulaTyre, SimpleMagicFormulaTyre
from tests.tyre.conftest import MF61_EXAMPLE_TIR, MF61_REFERENCE_TIR, SEDAN_REFERENCE_TIR


def test_linear_tyre_is_linear_with_iso_signs() -> None:
    tyre = LinearTyre(cornering_stiffness=80000.0, longitudinal_stiffness=1e5, camber_stiffness=2e3)
    out = tyre.forces(3000.0, np.array([0.0, 0.1]), np.array([0.05, 0.0]), np.array([0.0, 0.02]))
    # Fy = -C alpha - C_gamma gamma and Fx = C_kappa kappa, exactly (no load dependence).
    assert out.fy.tolist() == [-80000.0 * 0.05, -2e3 * 0.02]
    assert out.fx.tolist() == [0.0, 1e5 * 0.1]
    assert not tyre.has_rolling_resistance
    assert np.array_equal(tyre.forces(9000.0, 0.1, 0.05, 0.0).fy, out.fy[:1].reshape(()))


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"cornering_stiffness": 0.0, "longitudinal_stiffness": 1.0}, "cornering_stiffness must"),
        ({"cornering_stiffness": 1.0, "longitudinal_stiffness": -1.0}, "longitudinal_stiffness"),
        ({"cornering_stiffness": 1.0, "longitudinal_stiffness": 1.0, "camber_stiffness": -1.0},
         "camber_stiffness must be >= 0"),
    ],
)  # fmt: skip
def test_linear_tyre_rejects_bad_parameters(kwargs: dict[str, float], fragment: str) -> None:
    with pytest.raises(ValueError, match=fragment):
        LinearTyre(**kwargs)


def simple(**overrides: float) -> SimpleMagicFormulaTyre:
    values = dict(
        nominal_load=4000.0, mu_x=1.5, mu_y=1.4, load_sensitivity=-0.1,
        cornering_stiffness=80000.0, longitudinal_stiffness=1e5,
    )  # fmt: skip
    values.update(overrides)
    return SimpleMagicFormulaTyre(**values)  # type: ignore[arg-type]


def reference_magic_formula(b: float, c: float, d: float, e: float, x: np.ndarray) -> np.ndarray:
    return d * np.sin(c * np.arctan(b * x - e * (b * x - np.arctan(b * x))))


def test_simple_mf_pure_slip_is_the_four_coefficient_formula() -> None:
    tyre = simple(curvature_factor_x=0.4, curvature_factor_y=-0.3)
    fz = 5000.0
    mu_factor = 1.0 - 0.1 * (fz - 4000.0) / 4000.0
    kappa = np.linspace(-0.5, 0.5, 101)
    alpha = np.linspace(-0.4, 0.4, 101)
    dx, dy = 1.5 * mu_factor * fz, 1.4 * mu_factor * fz
    bx = 1e5 * fz / 4000.0 / (1.65 * dx)
    by = 80000.0 * fz / 4000.0 / (1.3 * dy)
    fx = tyre.forces(fz, kappa, 0.0, 0.0).fx
    fy = tyre.forces(fz, 0.0, alpha, 0.0).fy
    # Independent evaluation of D sin(C atan(B x - E (B x - atan B x))): round-off only.
    np.testing.assert_allclose(
        fx, reference_magic_formula(bx, 1.65, dx, 0.4, kappa), rtol=1e-12, atol=1e-8
    )
    np.testing.assert_allclose(
        fy, -reference_magic_formula(by, 1.3, dy, -0.3, alpha), rtol=1e-12, atol=1e-8
    )


def test_simple_mf_small_slip_stiffness_and_camber() -> None:
    tyre = simple(camber_stiffness=3000.0)
    fz = 6000.0
    # Slope at 1e-6 slip equals the load-scaled stiffness to 1e-6 (curvature terms are O(s^2)).
    assert tyre.forces(fz, 1e-6, 0.0, 0.0).fx / 1e-6 == pytest.approx(1e5 * 1.5, rel=1e-6)
    assert tyre.forces(fz, 0.0, 1e-6, 0.0).fy / 1e-6 == pytest.approx(-80000.0 * 1.5, rel=1e-6)
    assert tyre.forces(fz, 0.0, 0.0, 1e-6).fy / 1e-6 == pytest.approx(-3000.0 * 1.5, rel=1e-6)


def test_simple_mf_peak_friction_falls_with_load_when_sensitivity_is_negative() -> None:
    tyre = simple(load_sensitivity=-0.2)
    alpha = np.linspace(0.0, 0.6, 3001)
    mu = [
        np.max(np.abs(tyre.forces(fz, 0.0, alpha, 0.0).fy)) / fz for fz in (2000.0, 4000.0, 8000.0)
    ]
    # Peak mu = mu_y (1 - 0.2 dfz): 1.4*1.1, 1.4, 1.4*0.8; the 0.2 mrad grid reaches it to 1e-5.
    np.testing.assert_allclose(mu, [1.4 * 1.1, 1.4, 1.4 * 0.8], rtol=1e-5)
    mux, muy = tyre.friction(np.array([4000.0, 1e6]))
    assert mux[0] == 1.5 and muy[1] == pytest.approx(1.4 * 0.1)  # floored grip factor


@settings(max_examples=200, deadline=None)
@given(
    fz=st.floats(10.0, 20000.0), kappa=st.floats(-2.0, 2.0), alpha=st.floats(-1.5, 1.5),
    gamma=st.floats(-0.3, 0.3),
)  # fmt: skip
def test_simple_mf_stays_inside_the_friction_ellipse(
    fz: float, kappa: float, alpha: float, gamma: float
) -> None:
    tyre = simple(camber_stiffness=3000.0, curvature_factor_x=-2.0, curvature_factor_y=0.9)
    out = tyre.forces(fz, kappa, alpha, gamma)
    mux, muy = tyre.friction(fz)
    # (Fx/Dx)^2 + (Fy/Dy)^2 = sin^2(...) <= 1; 1e-12 for round-off.
    assert (out.fx / (mux * fz)) ** 2 + (out.fy / (muy * fz)) ** 2 <= 1.0 + 1e-12


def test_simple_mf_combined_slip_reduces_lateral_force() -> None:
    tyre = simple()
    pure = tyre.forces(4000.0, 0.0, 0.08, 0.0).fy
    braking = tyre.forces(4000.0, -0.1, 0.08, 0.0).fy
    assert abs(braking) < 0.8 * abs(pure)  # braking at 10 % slip costs well over 20 % of Fy


@pytest.mark.parametrize(
    ("field", "value", "bound"),
    [
        ("shape_factor_y", 2.0, "in \\(0, 2\\)"),
        ("curvature_factor_x", 1.5, "<= 1"),
        ("load_sensitivity", -1.5, "in \\[-1, 1\\]"),
        ("mu_x", 0.0, "> 0"),
        ("nominal_load", float("nan"), "> 0 N"),
    ],
)
def test_simple_mf_rejects_bad_parameters(field: str, value: float, bound: str) -> None:
    with pytest.raises(ValueError, match=f"{field} must be {bound}"):
        simple(**{field: value})


def test_mf_signs_follow_iso_w() -> None:
    tyre = MagicFormulaTyre.from_file(MF61_REFERENCE_TIR)
    out = tyre.forces(6752.0, np.array([0.1, 0.0, 0.0]), np.array([0.0, 0.05, -0.05]), 0.0)
    assert out.fx[0] > 0  # driving slip -> forward force
    assert out.fy[1] < 0 < out.fy[2]  # PKY1 < 0: positive alpha -> negative Fy
    assert out.mz[1] > 0  # aligning moment opposes the slip (positive alpha -> positive Mz)
    assert np.all(out.my < 0)  # rolling resistance opposes forward rolling


def test_mf_cornering_stiffness_follows_the_pressure_terms() -> None:
    tyre = MagicFormulaTyre.from_file(MF61_REFERENCE_TIR)
    c = tyre.coefficients
    alpha = 1e-4

    def slope(pressure: float) -> float:
        plus, minus = (
            tyre.forces(6752.0, 0.0, a, 0.0, pressure=pressure).fy for a in (alpha, -alpha)
        )
        return float(plus - minus) / (2 * alpha)

    def kya(pressure: float) -> float:  # (4.E25) at Fz = Fz0, zero camber
        dpi = (pressure - c.NOMPRES) / c.NOMPRES
        return (1 + c.PPY1 * dpi) * np.sin(c.PKY4 * np.arctan(1 / (c.PKY2 * (1 + c.PPY2 * dpi))))

    # The central difference removes the ply-steer offset; what is left of the shifts changes the
    # slope by far less than 1 %, while the two pressures differ by ~10 % in Kya.
    assert slope(3.0e5) / slope(2.0e5) == pytest.approx(kya(3.0e5) / kya(2.0e5), rel=1e-2)
    assert abs(kya(3.0e5) / kya(2.0e5) - 1) > 0.05


def test_setting_the_inflation_pressure_is_the_pressure_used_by_default() -> None:
    # setup.convert sets a setup's pressure on the model after reading the file; the pressure
    # factors, computed once per tyre, must follow (bit for bit those of pressure=...).
    tyre = MagicFormulaTyre.from_file(MF61_REFERENCE_TIR)
    args = (6000.0, np.array([0.0, 0.05]), np.array([0.04, -0.02]), 0.02)
    given = tyre.forces(*args, pressure=2.2e5)
    tyre.inflation_pressure = 2.2e5
    for field in ("fx", "fy", "mz", "my", "mx"):
        assert np.array_equal(getattr(tyre.forces(*args), field), getattr(given, field)), field
    assert not np.array_equal(
        given.fy, MagicFormulaTyre.from_file(MF61_REFERENCE_TIR).forces(*args).fy
    )
    with pytest.raises(ValueError, match="inflation_pressure must be > 0 Pa"):
        tyre.inflation_pressure = 0.0


def test_limit_check_mode_clamps_load_and_stops_at_standstill() -> None:
    strict = MagicFormulaTyre.from_file(MF61_EXAMPLE_TIR, use_mode=111)
    fz_max = strict.tir.number("FZMAX")
    at_max = strict.forces(fz_max, 0.05, 0.05, 0.0, speed=20.0)
    beyond = strict.forces(2.0 * fz_max, 0.05, 0.05, 0.0, speed=20.0)
    assert at_max.fy == beyond.fy  # saturated to FZMAX
    # Low-speed reduction: slip and the shifts vanish at zero speed, so Fx is exactly zero.
    assert strict.forces(5000.0, 0.2, 0.0, 0.0, speed=0.0).fx == 0.0
    free = MagicFormulaTyre.from_file(MF61_EXAMPLE_TIR, use_mode=221)
    assert free.forces(2.0 * fz_max, 0.05, 0.05, 0.0, speed=20.0).fy != beyond.fy


def test_alpha_star_digit_changes_only_large_slip_angles() -> None:
    star = MagicFormulaTyre.from_file(MF61_REFERENCE_TIR, use_mode=221)
    plain = MagicFormulaTyre.from_file(MF61_REFERENCE_TIR, use_mode=211)
    small = 1e-3
    # tan(a) = a (1 + a^2/3): at 1 mrad the two modes agree to ~1e-6.
    assert star.forces(6752.0, 0.0, small, 0.0).fy == pytest.approx(
        plain.forces(6752.0, 0.0, small, 0.0).fy, rel=1e-5
    )
    assert abs(star.forces(6752.0, 0.0, 0.6, 0.0).fy - plain.forces(6752.0, 0.0, 0.6, 0.0).fy) > 1.0


def test_pac2002_load_sensitivity_uses_lfzo() -> None:
    # LFZO = 0.81 makes the effective nominal load 0.81 * FNOMIN (4.E1); the reference sweeps were
    # run there. Scaling LFZO to 1 must change the forces at that load.
    tyre = MagicFormulaTyre.from_file(SEDAN_REFERENCE_TIR)
    unscaled = MagicFormulaTyre.from_file(SEDAN_REFERENCE_TIR, scaling={"LFZO": 1.0})
    load = 0.81 * 4850.0
    assert tyre.forces(load, 0.0, 0.1, 0.0).fy != unscaled.forces(load, 0.0, 0.1, 0.0).fy


def test_rolling_resistance_fades_for_a_locked_wheel_and_at_standstill() -> None:
    tyre = MagicFormulaTyre.from_file(MF61_REFERENCE_TIR)
    rolling = tyre.forces(6752.0, 0.0, 0.0, 0.0, speed=20.0).my
    locked = tyre.forces(6752.0, -1.0, 0.0, 0.0, speed=20.0).my
    still = tyre.forces(6752.0, 0.0, 0.0, 0.0, speed=0.0).my
    # QSY1 = 0.01: My ~ -0.01 R0 Fz0 ~ -27 N m when rolling; a wheel that does not turn
    # (kappa = -1) or a car at rest has none (MFeval's low-speed handling), exactly.
    assert -40.0 < rolling < -20.0
    assert abs(locked) < 1e-12 and still == 0.0


def test_with_scaling_merges_overrides() -> None:
    base = MagicFormulaTyre.from_file(MF61_REFERENCE_TIR, scaling={"LMUX": 0.8})
    both = base.with_scaling({"LMUY": 0.9})
    assert (both.coefficients.LMUX, both.coefficients.LMUY) == (0.8, 0.9)
    assert base.coefficients.LMUY == 1.0  # the original is unchanged
