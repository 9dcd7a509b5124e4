"""Combined slip (4.E50-4.E67): the weightings G_xalpha and G_ykappa and the induced S_Vykappa.

Fx = G_xalpha Fx0 and Fy = G_ykappa Fy0 + S_Vykappa. Each weighting is a ratio of two cosine
shapes that share B and E, evaluated together as the two rows of one array.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from cornerlab.tyre.mf.coefficients import MagicFormulaCoefficients
from cornerlab.tyre.mf.inputs import Inputs
from cornerlab.tyre.mf.pure_slip import PureLateral, PureLongitudinal
from cornerlab.tyre.mf.shape import (
    ONE,
    constant,
    cos_atan_and_base,
    cosine_shape,
    cosine_shape_partials,
)


class CombinedTerms(NamedTuple):
    """Coefficient-only terms of the combined-slip section (0-d arrays)."""

    load_constant: np.ndarray
    """Constant parts of the rows linear in dfz: E_xalpha, S_Hykappa, E_ykappa and
    D_Vykappa / (mu_y Fz) without its camber term."""
    load_slope: np.ndarray
    rbx1: np.ndarray
    """RBX1 LXAL."""
    rbx2: np.ndarray
    rbx3: np.ndarray
    """RBX3 LXAL."""
    rcx1: np.ndarray
    rhx1: np.ndarray
    rby1: np.ndarray
    """RBY1 LYKA."""
    rby2: np.ndarray
    rby3: np.ndarray
    rby4: np.ndarray
    """RBY4 LYKA."""
    rcy1: np.ndarray
    rc: np.ndarray
    """(RCX1, RCY1) in the (2, 1, 1) shape of the stacked weightings."""
    rvy3: np.ndarray
    """RVY3 LVYKA."""
    rvy4: np.ndarray
    rvy5: np.ndarray
    rvy6: np.ndarray
    # Derivative constants [1/N] and products.
    dexa_dfz: np.ndarray
    dshyk_dfz: np.ndarray
    deyk_dfz: np.ndarray
    ddvyk_dfz: np.ndarray
    minus_rbx2: np.ndarray
    minus_rby2: np.ndarray
    minus_rvy4: np.ndarray
    rvy5_rvy6: np.ndarray


def combined_terms(c: MagicFormulaCoefficients) -> CombinedTerms:
    """The combined-slip coefficient-only terms (LXAL, LYKA, LVYKA folded in)."""
    r = 1.0 / (c.LFZO * c.FNOMIN)
    return CombinedTerms(
        load_constant=np.array([[c.REX1], [c.RHY1], [c.REY1], [c.RVY1 * c.LVYKA]]),
        load_slope=np.array([[c.REX2], [c.RHY2], [c.REY2], [c.RVY2 * c.LVYKA]]),
        rbx1=constant(c.RBX1 * c.LXAL),
        rbx2=constant(c.RBX2),
        rbx3=constant(c.RBX3 * c.LXAL),
        rcx1=constant(c.RCX1),
        rhx1=constant(c.RHX1),
        rby1=constant(c.RBY1 * c.LYKA),
        rby2=constant(c.RBY2),
        rby3=constant(c.RBY3),
        rby4=constant(c.RBY4 * c.LYKA),
        rcy1=constant(c.RCY1),
        rc=np.array([c.RCX1, c.RCY1], dtype=float).reshape(2, 1, 1),
        rvy3=constant(c.RVY3 * c.LVYKA),
        rvy4=constant(c.RVY4),
        rvy5=constant(c.RVY5),
        rvy6=constant(c.RVY6),
        dexa_dfz=constant(c.REX2 * r),
        dshyk_dfz=constant(c.RHY2 * r),
        deyk_dfz=constant(c.REY2 * r),
        ddvyk_dfz=constant(c.RVY2 * c.LVYKA * r),
        minus_rbx2=constant(-c.RBX2),
        minus_rby2=constant(-c.RBY2),
        minus_rvy4=constant(-c.RVY4),
        rvy5_rvy6=constant(c.RVY5 * c.RVY6),
    )


class CombinedPartials(NamedTuple):
    """Partials of Fx, Fy [N per unit of Fz, kappa, alpha*, gamma] and of what the aligning
    moment reads: G_ykappa [-] and S_Vykappa [N]."""

    fx_fz: np.ndarray
    fx_kappa: np.ndarray
    fx_alpha: np.ndarray
    fx_gamma: np.ndarray
    fy_fz: np.ndarray
    fy_kappa: np.ndarray
    fy_alpha: np.ndarray
    fy_gamma: np.ndarray
    gyk_fz: np.ndarray
    gyk_kappa: np.ndarray
    gyk_alpha: np.ndarray
    gyk_gamma: np.ndarray
    svyk_fz: np.ndarray
    svyk_kappa: np.ndarray
    svyk_alpha: np.ndarray
    svyk_gamma: np.ndarray


class Combined(NamedTuple):
    """Combined-slip forces and what the aligning moment reads."""

    fx: np.ndarray
    """Longitudinal force [N]."""
    fy: np.ndarray
    """Lateral force [N]."""
    gyk: np.ndarray
    """Weighting G_ykappa [-]."""
    svyk: np.ndarray
    """Induced vertical shift S_Vykappa [N]."""
    partials: CombinedPartials | None


def combined_slip(
    terms: CombinedTerms,
    x: Inputs,
    lon: PureLongitudinal,
    lat: PureLateral,
    derivatives: bool,
) -> Combined:
    """Fx and Fy under combined slip [N] (4.E50-4.E67)."""
    t, kappa, alpha_s, gs2 = terms, x.kappa, x.alpha_s, x.gamma_s2
    exa_poly, shyk, eyk_poly, dvyk_poly = t.load_constant + t.load_slope * x.dfz
    # The two weightings' four cosine shapes are one evaluation over arrays of shape (2, 2, n):
    # axis 0 G_xalpha, G_ykappa; axis 1 the shifted slip, the shift alone. B and E, shared by
    # the two shapes of a weighting, are written into (2, 1, n) arrays as they are computed.
    n = kappa.size
    b = np.empty((2, 1, n))
    e = np.empty((2, 1, n))
    slip = np.empty((2, 2, n))
    np.minimum(exa_poly, ONE, out=e[0, 0])  # E_xalpha (4.E56)
    bxa_camber = t.rbx1 + t.rbx3 * gs2
    bxa_z = t.rbx2 * kappa
    bxa_cos, bxa_base = cos_atan_and_base(bxa_z)
    np.multiply(bxa_camber, bxa_cos, out=b[0, 0])  # B_xalpha (4.E54)
    # G_xalpha = G(alpha* + S_Hxalpha) / G(S_Hxalpha) (4.E51, 4.E53, 4.E57).
    np.add(alpha_s, t.rhx1, out=slip[0, 0])
    slip[0, 1] = t.rhx1
    np.minimum(eyk_poly, ONE, out=e[1, 0])  # E_ykappa (4.E64)
    byk_camber = t.rby1 + t.rby4 * gs2
    byk_z = t.rby2 * (alpha_s - t.rby3)
    byk_cos, byk_base = cos_atan_and_base(byk_z)
    np.multiply(byk_camber, byk_cos, out=b[1, 0])  # B_ykappa (4.E62)
    # G_ykappa = G(kappa + S_Hykappa) / G(S_Hykappa) (4.E59, 4.E61, 4.E65).
    np.add(kappa, shyk, out=slip[1, 0])
    slip[1, 1] = shyk
    dvyk_camber = dvyk_poly + t.rvy3 * x.gamma_s
    dvyk_load = lat.dy * dvyk_camber
    dvyk_z = t.rvy4 * alpha_s
    dvyk_cos, dvyk_base = cos_atan_and_base(dvyk_z)
    dvyk = dvyk_load * dvyk_cos  # (4.E67)
    svyk_z = t.rvy6 * kappa
    svyk_angle = t.rvy5 * np.arctan(svyk_z)
    svyk_sin = np.sin(svyk_angle)
    svyk = dvyk * svyk_sin  # (4.E66)
    if x.smooth is not None:
        svyk = svyk * x.smooth
    if not derivatives:
        w = cosine_shape(b, t.rc, e, slip)
        gxa, gyk = w[:, 0] / w[:, 1]
        return Combined(gxa * lon.fx0, gyk * lat.fy0 + svyk, gyk, svyk, None)

    lon_p, lat_p = lon.partials, lat.partials
    assert lon_p is not None and lat_p is not None
    w_p = cosine_shape_partials(b, t.rc, e, slip)
    denominator = w_p.value[:, 1]
    g = w_p.value[:, 0] / denominator
    gxa, gyk = g
    # dG/dB, dG/dE and dG/d(slip) of each weighting (quotient rule over the two shapes).
    w_b = w_p.d_u * slip
    gxa_b, gyk_b = (w_b[:, 0] - g * w_b[:, 1]) / denominator
    gxa_e, gyk_e = (w_p.d_e[:, 0] - g * w_p.d_e[:, 1]) / denominator
    w_x = w_p.d_u * b
    gyk_x = (w_x[1, 0] - gyk * w_x[1, 1]) / denominator[1]
    # Only the numerators see alpha* (G_xalpha) and kappa (G_ykappa).
    dgxa_dalpha, dgyk_dkappa = w_x[:, 0] / denominator
    # d cos(atan z)/dz = -z cos / (1 + z²), times the camber factor: B (-z) / (1 + z²) dz.
    dbxa_dkappa = b[0, 0] * t.minus_rbx2 * bxa_z / bxa_base
    dbxa_dgamma = t.rbx3 * x.dgamma_s2 * bxa_cos
    dexa_dfz = (exa_poly < ONE) * t.dexa_dfz
    dgxa_dfz = gxa_e * dexa_dfz
    dgxa_dkappa = gxa_b * dbxa_dkappa
    dgxa_dgamma = gxa_b * dbxa_dgamma
    fx0 = lon.fx0
    fx_fz = dgxa_dfz * fx0 + gxa * lon_p.fx0_fz
    fx_kappa = dgxa_dkappa * fx0 + gxa * lon_p.fx0_kappa
    fx_alpha = dgxa_dalpha * fx0
    fx_gamma = dgxa_dgamma * fx0 + gxa * lon_p.fx0_gamma

    dbyk_dalpha = b[1, 0] * t.minus_rby2 * byk_z / byk_base
    dbyk_dgamma = t.rby4 * x.dgamma_s2 * byk_cos
    deyk_dfz = (eyk_poly < ONE) * t.deyk_dfz
    dgyk_dfz = gyk_x * t.dshyk_dfz + gyk_e * deyk_dfz
    dgyk_dalpha = gyk_b * dbyk_dalpha
    dgyk_dgamma = gyk_b * dbyk_dgamma

    ddvyk_dfz = (lat_p.dy_fz * dvyk_camber + lat.dy * t.ddvyk_dfz) * dvyk_cos
    ddvyk_dgamma = (lat_p.dy_gamma * dvyk_camber + lat.dy * t.rvy3 * x.dgamma_s) * dvyk_cos
    ddvyk_dalpha = dvyk * t.minus_rvy4 * dvyk_z / dvyk_base
    dsvyk_dkappa = dvyk * np.cos(svyk_angle) * t.rvy5_rvy6 / (ONE + svyk_z * svyk_z)
    dsvyk_dfz = ddvyk_dfz * svyk_sin
    dsvyk_dalpha = ddvyk_dalpha * svyk_sin
    dsvyk_dgamma = ddvyk_dgamma * svyk_sin
    if x.smooth is not None:
        dsvyk_dkappa = dsvyk_dkappa * x.smooth
        dsvyk_dfz = dsvyk_dfz * x.smooth
        dsvyk_dalpha = dsvyk_dalpha * x.smooth
        dsvyk_dgamma = dsvyk_dgamma * x.smooth
    fy0 = lat.fy0
    fy_fz = dgyk_dfz * fy0 + gyk * lat_p.fy0_fz + dsvyk_dfz
    fy_kappa = dgyk_dkappa * fy0 + dsvyk_dkappa
    fy_alpha = dgyk_dalpha * fy0 + gyk * lat_p.fy0_alpha + dsvyk_dalpha
    fy_gamma = dgyk_dgamma * fy0 + gyk * lat_p.fy0_gamma + dsvyk_dgamma
    partials = CombinedPartials(
        fx_fz, fx_kappa, fx_alpha, fx_gamma, fy_fz, fy_kappa, fy_alpha, fy_gamma,
        dgyk_dfz, dgyk_dkappa, dgyk_dalpha, dgyk_dgamma,
        dsvyk_dfz, dsvyk_dkappa, dsvyk_dalpha, dsvyk_dgamma,
    )  # fmt: skip
    return Combined(gxa * fx0, gyk * fy0 + svyk, gyk, svyk, partials)
