"""Pacejka Magic Formula 5.2 / 6.1 / 6.2 from a TNO/Adams `.tir` property file (SPEC §4).

Steady-state pure and combined slip Fx, Fy, Mz, rolling resistance My and overturning Mx, with
load, camber and inflation-pressure dependence and every scaling factor, after Pacejka (2012)
"Tyre and Vehicle Dynamics", 3rd ed., Section 4.3.2 and Appendix 3, in the variant implemented by
MFeval (Marco Furlan Tassara) and its Julia port MFeval.jl, against which it is validated
(`tests/tyre/test_tyre_reference.py`, figures in `docs/tyres.md`). Turn slip and transient
terms are not modelled (steady state). MF 6.2 differs from 6.1 only in the loaded and effective
rolling radius and contact-patch equations, none of which enter these steady-state forces, so
both use the same equations here. Axes are ISO-W (TYDEX-W), as in the `.tir` files.

The evaluation is split along MFeval's sections, one module each in `cornerlab.tyre.mf`:
coefficients, version and use mode (`coefficients`), inputs and limit checks (`inputs`), pure
slip Fx0 and Fy0 (`pure_slip`), combined slip G_xalpha and G_ykappa (`combined_slip`), and the
moments My, Mx, Mz (`moments`). Coefficient-only terms are computed once per tyre, and the
pressure factors once for its inflation pressure. Each section can return the partial
derivatives of its results in the same pass (`MagicFormulaTyre.forces_and_derivatives`).

Use modes follow MFeval's `useMode` digits (see `UseMode`); the default 221 is the mode of the
reference outputs: no limit checks or low-speed reduction, alpha* = tan(alpha), gamma* =
sin(gamma), combined slip, no turn slip.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from cornerlab.tyre._common import check_side, unloaded_derivatives_to_zero, unloaded_to_zero
from cornerlab.tyre.base import Side, TyreDerivatives, TyreForces, TyrePartials
from cornerlab.tyre.mf.coefficients import (
    DEFAULT_USE_MODE,
    MagicFormulaCoefficients,
    UseMode,
    extract_coefficients,
    formula_version,
)
from cornerlab.tyre.mf.combined_slip import CombinedTerms, combined_slip, combined_terms
from cornerlab.tyre.mf.inputs import Inputs, PressureFactors, prepare_inputs, pressure_factors
from cornerlab.tyre.mf.moments import (
    AligningTerms,
    MomentPartials,
    OverturningTerms,
    RollingTerms,
    aligning_moment,
    aligning_terms,
    overturning_moment,
    overturning_terms,
    rolling_resistance,
    rolling_terms,
)
from cornerlab.tyre.mf.pure_slip import (
    LateralTerms,
    LongitudinalTerms,
    lateral_terms,
    longitudinal_terms,
    pure_lateral,
    pure_longitudinal,
)
from cornerlab.tyre.mf.shape import ZERO
from cornerlab.tyre.tir import TirError, TirFile, parse_tir, read_tir_text, sha256_of_text


class MagicFormulaTerms(NamedTuple):
    """The coefficient-only terms of every section, computed once per tyre."""

    coefficients: MagicFormulaCoefficients
    longitudinal: LongitudinalTerms
    lateral: LateralTerms
    combined: CombinedTerms
    rolling: RollingTerms
    overturning: OverturningTerms
    aligning: AligningTerms


def precompute(c: MagicFormulaCoefficients, mf52: bool) -> MagicFormulaTerms:
    """The coefficient-only terms of `c` (`mf52`: the MF 5.2 variant of Fy0, My and Mz)."""
    return MagicFormulaTerms(
        c,
        longitudinal_terms(c),
        lateral_terms(c, mf52),
        combined_terms(c),
        rolling_terms(c, mf52),
        overturning_terms(c),
        aligning_terms(c, mf52),
    )


Quad = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""Partials of one quantity with respect to (Fz, kappa, alpha, gamma)."""


class Evaluation(NamedTuple):
    """Forces and moments of `evaluate`, left as in the file (no mirroring), with partials."""

    fx: np.ndarray
    fy: np.ndarray
    mz: np.ndarray | None
    """None when moments were not asked for."""
    my: np.ndarray | None
    """None when the tyre has no rolling resistance."""
    mx: np.ndarray | None
    """None when moments were not asked for or the tyre has no Mx."""
    partials: tuple[Quad, Quad, Quad | None, Quad | None] | None
    """Partials of (Fx, Fy, My, Mz) with respect to the given (Fz, kappa, alpha, gamma)."""


def _chained(
    fz: np.ndarray, kappa: np.ndarray, alpha: np.ndarray, gamma: np.ndarray, x: Inputs
) -> Quad:
    """Partials with respect to the given inputs from those of the equations (`Inputs.chain_*`;
    None stands for 1 and costs nothing)."""
    if x.chain_fz is not None:
        fz = fz * x.chain_fz
    if x.chain_kappa is not None:
        kappa = kappa * x.chain_kappa
    if x.chain_alpha is not None:
        alpha = alpha * x.chain_alpha
    if x.chain_gamma is not None:
        gamma = gamma * x.chain_gamma
    return fz, kappa, alpha, gamma


def evaluate(
    terms: MagicFormulaTerms,
    mode: UseMode,
    fz: np.ndarray,
    kappa: np.ndarray,
    alpha: np.ndarray,
    gamma: np.ndarray,
    pf: PressureFactors,
    speed: np.ndarray,
    *,
    moments: bool,
    rolling_resistance_moment: bool,
    overturning: bool,
    derivatives: bool,
) -> Evaluation:
    """Forces and moments of the tyre described by `terms`, left as in the file.

    Inputs are 1-D float arrays of one length: load [N] (>= 0), slip [-], slip angle [rad],
    inclination [rad]; `pf` the pressure factors (`pressure_factors`), `speed` the forward speed
    [m/s] (>= 0, 0-d or such an array). Equation numbers in the section modules refer to
    Pacejka (2012) Appendix 3 (4.E..) and Besselink et al. (2010) (A..).
    """
    c = terms.coefficients
    x = prepare_inputs(c, mode, fz, kappa, alpha, gamma, speed, derivatives)
    lon = pure_longitudinal(terms.longitudinal, pf, x, derivatives)
    lat = pure_lateral(terms.lateral, pf, x, derivatives)
    comb = combined_slip(terms.combined, x, lon, lat, derivatives)
    my: np.ndarray | None = None
    my_p: MomentPartials | None = None
    if rolling_resistance_moment:
        my, my_p = rolling_resistance(terms.rolling, pf, x, comb, derivatives)
    mz = mx = None
    mz_p: MomentPartials | None = None
    if moments:
        if overturning:
            mx = overturning_moment(terms.overturning, pf, x, comb.fy)
        mz, mz_p = aligning_moment(terms.aligning, pf, x, lon, lat, comb, derivatives)
    if not derivatives:
        return Evaluation(comb.fx, comb.fy, mz, my, mx, None)

    cp = comb.partials
    assert cp is not None
    fx_p = _chained(cp.fx_fz, cp.fx_kappa, cp.fx_alpha, cp.fx_gamma, x)
    fy_p = _chained(cp.fy_fz, cp.fy_kappa, cp.fy_alpha, cp.fy_gamma, x)
    my_partials = mz_partials = None
    if my_p is not None:
        my_fz, my_kappa, my_alpha, my_gamma = _chained(
            my_p.fz, my_p.kappa, my_p.alpha, my_p.gamma, x
        )
        if my_p.kappa_given is not None:
            my_kappa = my_kappa + my_p.kappa_given
        my_partials = (my_fz, my_kappa, my_alpha, my_gamma)
    if mz_p is not None:
        mz_partials = _chained(mz_p.fz, mz_p.kappa, mz_p.alpha, mz_p.gamma, x)
    return Evaluation(comb.fx, comb.fy, mz, my, mx, (fx_p, fy_p, my_partials, mz_partials))


class MagicFormulaTyre:
    """A Pacejka Magic Formula tyre read from a `.tir` property file.

    Parameters
    ----------
    tir : Parsed property file (`load_tir` / `parse_tir`).
    scaling : Overrides of the file's scaling factors, e.g. `{"LMUY": 0.9}` (MF 5.2 names
        LGAY/LGAZ stand for LKYC/LKZC).
    use_mode : MFeval useMode digits (`UseMode`); default 221.
    sha256 : Hash of the file text, when known.

    Attributes
    ----------
    unloaded_radius : Unloaded radius R0 (UNLOADED_RADIUS) [m].
    nominal_load : Nominal load FNOMIN [N].
    nominal_pressure : Nominal inflation pressure NOMPRES [Pa]; None when the file has none.
    inflation_pressure : INFLPRES (else NOMPRES) [Pa]; used when `forces` gets no pressure.
    reference_speed : LONGVL [m/s]; used when `forces` gets no speed.
    side : "left" or "right" from TYRESIDE (left when absent).
    fittyp : FITTYP (6 for a PAC2002 file without one).
    version : "5.2", "6.1" or "6.2".
    vertical_stiffness : VERTICAL_STIFFNESS [N/m]; None when absent.
    coefficients : The `MagicFormulaCoefficients` the equations read.
    """

    def __init__(
        self,
        tir: TirFile,
        scaling: Mapping[str, float] | None = None,
        use_mode: int = DEFAULT_USE_MODE,
        sha256: str | None = None,
    ) -> None:
        self.tir = tir
        self.use_mode = UseMode.from_code(use_mode)
        self.fittyp, self.version = formula_version(tir)
        self.coefficients = extract_coefficients(tir, scaling)
        self.scaling = dict(scaling or {})
        self.sha256 = sha256
        c = self.coefficients
        self.unloaded_radius = c.UNLOADED_RADIUS
        self.nominal_load = c.FNOMIN
        self.reference_speed = c.LONGVL
        self.nominal_pressure: float | None = tir.number("NOMPRES") if "NOMPRES" in tir else None
        inflation = tir.number("INFLPRES") if "INFLPRES" in tir else c.NOMPRES
        if not inflation > 0:
            raise TirError(f"{tir.source}:{tir.line_of('INFLPRES')}: INFLPRES must be > 0")
        self._terms = precompute(c, mf52=self.version == "5.2")
        self._factor_cache: dict[float, PressureFactors] = {}
        self.inflation_pressure = inflation
        self.vertical_stiffness: float | None = (
            tir.number("VERTICAL_STIFFNESS") if "VERTICAL_STIFFNESS" in tir else None
        )
        side_text = (tir.string("TYRESIDE") or "LEFT").strip().upper()
        if side_text not in ("LEFT", "RIGHT"):
            raise TirError(
                f"{tir.source}:{tir.line_of('TYRESIDE')}: TYRESIDE must be LEFT or RIGHT "
                f"(got {side_text!r})"
            )
        self.side: Side = "left" if side_text == "LEFT" else "right"
        self._has_my = any(getattr(c, f"QSY{i}") != 0.0 for i in range(1, 7))
        self._has_mx = any(getattr(c, f"QSX{i}") != 0.0 for i in range(1, 15))

    @classmethod
    def from_file(
        cls,
        path: str | Path,
        scaling: Mapping[str, float] | None = None,
        use_mode: int = DEFAULT_USE_MODE,
    ) -> MagicFormulaTyre:
        """Read a `.tir` file (TirError with the line number when malformed); `sha256` is that
        of the text, as `sha256_of_text` (the service's key for the same file)."""
        text = read_tir_text(path)
        tir = parse_tir(text, source=str(path))
        return cls(tir, scaling=scaling, use_mode=use_mode, sha256=sha256_of_text(text))

    @classmethod
    def from_text(
        cls,
        text: str,
        scaling: Mapping[str, float] | None = None,
        use_mode: int = DEFAULT_USE_MODE,
        source: str = "<tir>",
    ) -> MagicFormulaTyre:
        """Build from the text of a `.tir` file; `source` names it in error messages."""
        tir = parse_tir(text, source=source)
        return cls(tir, scaling=scaling, use_mode=use_mode, sha256=sha256_of_text(text))

    def with_scaling(self, scaling: Mapping[str, float]) -> MagicFormulaTyre:
        """A copy with further scaling overrides (merged over the current ones)."""
        merged = {**self.scaling, **scaling}
        return MagicFormulaTyre(self.tir, merged, self.use_mode.code, self.sha256)

    @property
    def has_rolling_resistance(self) -> bool:
        """True when the file has rolling-resistance coefficients (a non-zero QSY1..QSY6)."""
        return self._has_my

    @property
    def has_overturning_moment(self) -> bool:
        """True when the file has overturning-moment coefficients (a non-zero QSX1..QSX14)."""
        return self._has_mx

    @property
    def inflation_pressure(self) -> float:
        """INFLPRES (else NOMPRES) [Pa], or the setup's pressure; used when `forces` gets none."""
        return self._inflation_pressure

    @inflation_pressure.setter
    def inflation_pressure(self, value: float) -> None:
        # A setup may set its own pressure on the model (`setup.convert`): its pressure factors
        # are computed here, once, as the file's are.
        if not value > 0:
            raise ValueError(f"inflation_pressure must be > 0 Pa (got {value!r})")
        self._inflation_pressure = float(value)
        self._nominal_factors = pressure_factors(self.coefficients, value, self.use_mode)

    def _pressure_factors_at(self, pressure: float) -> PressureFactors:
        """Pressure factors at one pressure [Pa], kept for the last few pressures asked for."""
        factors = self._factor_cache.get(pressure)
        if factors is None:
            if len(self._factor_cache) >= 16:
                self._factor_cache.clear()
            factors = pressure_factors(self.coefficients, pressure, self.use_mode)
            self._factor_cache[pressure] = factors
        return factors

    def forces(
        self,
        fz: ArrayLike,
        kappa: ArrayLike,
        alpha: ArrayLike,
        gamma: ArrayLike,
        *,
        pressure: ArrayLike | None = None,
        speed: ArrayLike | None = None,
        side: Side = "left",
        moments: bool = True,
    ) -> TyreForces:
        """Elementwise forces and moments in ISO-W axes (see `TyreModel.forces`).

        Parameters
        ----------
        fz : Vertical load [N]; Fz <= 0 gives exactly zero forces and moments.
        kappa : Longitudinal slip [-], positive when driving.
        alpha : Slip angle [rad].
        gamma : Inclination angle [rad].
        pressure : Inflation pressure [Pa] (> 0); None = `inflation_pressure`.
        speed : Forward speed of the wheel centre [m/s] (>= 0); None = `reference_speed`.
        side : Side the wheel is on; the other side than the file's is mirrored.
        moments : False skips Mz and Mx (zeros).
        """
        return self._run(fz, kappa, alpha, gamma, pressure, speed, side, moments, False)[0]

    def forces_and_derivatives(
        self,
        fz: ArrayLike,
        kappa: ArrayLike,
        alpha: ArrayLike,
        gamma: ArrayLike,
        *,
        pressure: ArrayLike | None = None,
        speed: ArrayLike | None = None,
        side: Side = "left",
        moments: bool = True,
    ) -> tuple[TyreForces, TyreDerivatives]:
        """`forces` and its partials with respect to Fz, kappa, alpha and gamma, in one pass
        (see `TyreModel.forces_and_derivatives`); Mz's partials only when `moments`."""
        forces, derivatives = self._run(
            fz, kappa, alpha, gamma, pressure, speed, side, moments, True
        )
        assert derivatives is not None
        return forces, derivatives

    def _run(
        self,
        fz: ArrayLike,
        kappa: ArrayLike,
        alpha: ArrayLike,
        gamma: ArrayLike,
        pressure: ArrayLike | None,
        speed: ArrayLike | None,
        side: Side,
        moments: bool,
        derivatives: bool,
    ) -> tuple[TyreForces, TyreDerivatives | None]:
        """Checks, broadcasting, mirroring and the lifted-wheel zeros around `evaluate`."""
        check_side(side)
        fz_a = np.asarray(fz, dtype=float)
        kappa_a = np.asarray(kappa, dtype=float)
        alpha_a = np.asarray(alpha, dtype=float)
        gamma_a = np.asarray(gamma, dtype=float)
        p_a = None if pressure is None else np.asarray(pressure, dtype=float)
        v_a = None if speed is None else np.asarray(speed, dtype=float)
        # count_nonzero: a C call, where ndarray.any() and .all() go through Python wrappers.
        if p_a is not None and np.count_nonzero(p_a <= ZERO):
            raise ValueError(f"pressure must be > 0 Pa (got min {np.min(p_a):g})")
        if v_a is not None and np.count_nonzero(v_a < ZERO):
            raise ValueError(f"speed must be >= 0 m/s (got min {np.min(v_a):g}); no reversing")
        shape = fz_a.shape
        if not (
            kappa_a.shape == shape
            and alpha_a.shape == shape
            and gamma_a.shape == shape
            and (p_a is None or p_a.ndim == 0 or p_a.shape == shape)
            and (v_a is None or v_a.ndim == 0 or v_a.shape == shape)
        ):
            shapes = [a.shape for a in (fz_a, kappa_a, alpha_a, gamma_a, p_a, v_a) if a is not None]
            shape = np.broadcast_shapes(*shapes)

        one_d = len(shape) == 1  # the evaluation's own shape: nothing to reshape

        def flat(a: np.ndarray) -> np.ndarray:
            if a.shape == shape:
                return a if one_d else a.reshape(-1)
            return np.broadcast_to(a, shape).reshape(-1)

        fz_f, kappa_f, alpha_f, gamma_f = flat(fz_a), flat(kappa_a), flat(alpha_a), flat(gamma_a)
        if p_a is None:
            pf = self._nominal_factors
        elif p_a.ndim == 0:
            pf = self._pressure_factors_at(float(p_a))
        else:
            pf = pressure_factors(self.coefficients, flat(p_a), self.use_mode)
        # One speed stays a 0-d array (V = 0 then gives inf in VXLOW / V, not an exception).
        if v_a is None:
            speed_f = np.asarray(self.reference_speed, dtype=float)
        elif v_a.ndim == 0:
            speed_f = v_a
        else:
            speed_f = flat(v_a)
        mirror = side != self.side
        if mirror:
            alpha_f = -alpha_f
            gamma_f = -gamma_f
        loaded = fz_f > ZERO
        all_loaded = np.count_nonzero(loaded) == loaded.size
        result = evaluate(
            self._terms,
            self.use_mode,
            fz_f if all_loaded else np.where(loaded, fz_f, 0.0),
            kappa_f,
            alpha_f,
            gamma_f,
            pf,
            speed_f,
            moments=moments,
            rolling_resistance_moment=self._has_my,
            overturning=self._has_mx,
            derivatives=derivatives,
        )

        fx, fy, mz, my, mx = result.fx, result.fy, result.mz, result.my, result.mx
        if mirror:
            # Q_R(a, k, g) = -Q_L(-a, k, -g) for Fy, Mz and Mx.
            fy = -fy
            mz = None if mz is None else -mz
            mx = None if mx is None else -mx
        forces = TyreForces(
            _shaped(fx, shape, one_d),
            _shaped(fy, shape, one_d),
            np.zeros(shape) if mz is None else _shaped(mz, shape, one_d),
            np.zeros(shape) if my is None else _shaped(my, shape, one_d),
            np.zeros(shape) if mx is None else _shaped(mx, shape, one_d),
        )
        if not all_loaded:
            forces = unloaded_to_zero(loaded.reshape(shape), *_fields(forces))
        if result.partials is None:
            return forces, None

        fx_p, fy_p, my_p, mz_p = result.partials
        # Mirrored: dQ_R/d(a, g) = -dQ_L/d(a, g) for Fx, My; dQ_R/d(Fz, k) = -dQ_L/d(Fz, k)
        # for Fy, Mz.
        derivatives_out = TyreDerivatives(
            _partials(fx_p, shape, one_d, False, mirror),
            _partials(fy_p, shape, one_d, mirror, False),
            _partials(my_p, shape, one_d, False, mirror),
            _partials(mz_p, shape, one_d, mirror, False),
        )
        if not all_loaded:
            derivatives_out = unloaded_derivatives_to_zero(loaded.reshape(shape), derivatives_out)
        return forces, derivatives_out


def _shaped(a: np.ndarray, shape: tuple[int, ...], one_d: bool) -> np.ndarray:
    """A 1-D result in the inputs' broadcast `shape` (`one_d`: it has it already)."""
    return a if one_d else a.reshape(shape)


def _partials(
    p: Quad | None, shape: tuple[int, ...], one_d: bool, negate_load: bool, negate_angle: bool
) -> TyrePartials:
    """TyrePartials in `shape` (zeros for None), with the (Fz, kappa) or (alpha, gamma)
    partials negated as asked."""
    if p is None:
        return TyrePartials(np.zeros(shape), np.zeros(shape), np.zeros(shape), np.zeros(shape))
    fz, kappa, alpha, gamma = p
    if negate_load:
        fz, kappa = -fz, -kappa
    if negate_angle:
        alpha, gamma = -alpha, -gamma
    if not one_d:
        fz, kappa = fz.reshape(shape), kappa.reshape(shape)
        alpha, gamma = alpha.reshape(shape), gamma.reshape(shape)
    return TyrePartials(fz, kappa, alpha, gamma)


def _fields(f: TyreForces) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    return f.fx, f.fy, f.mz, f.my, f.mx


__all__ = [
    "DEFAULT_USE_MODE",
    "MagicFormulaCoefficients",
    "MagicFormulaTerms",
    "MagicFormulaTyre",
    "TirError",
    "UseMode",
    "evaluate",
    "extract_coefficients",
    "formula_version",
    "precompute",
]
