"""Exact potential flow about Joukowski and Karman-Trefftz airfoils (conformal mapping).

Imported by the aero tests as ``from conformal import karman_trefftz``; also run as a script
by ``python tests/aero/test_vortex.py`` for the tables of docs/aero.md.

The circle |zeta - zeta_0| = R through zeta = b = 1 (zeta_0 = x0 + i y0) maps to the airfoil by
z = n b [(zeta + b)^n + (zeta - b)^n] / [(zeta + b)^n - (zeta - b)^n], n = 2 - tau / pi, tau the
trailing-edge angle; tau = 0 gives n = 2, Joukowski's z = zeta + b^2 / zeta, whose trailing edge
is a cusp. The flow about the circle at incidence a with the Kutta condition at zeta = b is
dF/dzeta = e^{-ia} - R^2 e^{ia} / (zeta - zeta_0)^2 + i Gamma / (2 pi (zeta - zeta_0)),
Gamma = 4 pi R sin(a + beta), b - zeta_0 = R e^{-i beta}; the surface speed is
|dF/dzeta| / |dz/dzeta|, cl = 2 Gamma / c, and the moment about any point follows from
Blasius' theorem; here cm about the quarter chord is integrated from the exact Cp with a
fine trapezoid rule (Milne-Thomson, Theoretical Aerodynamics, Ch. VII; Katz & Plotkin 2001,
Sec. 6.7).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ExactAirfoil:
    """Nodes and the exact solution of one conformal-map airfoil at one incidence.

    nodes: (n + 1, 2) clockwise from the lower trailing edge, unit chord along +x, leading edge
    at the origin; incidence_deg: to that chord line; cl, cm (about (0.25, 0), nose up);
    cp: exact Cp at the nodes; cp_mid: exact Cp at the circle parameter midway between nodes
    (next to each panel's collocation point).
    """

    nodes: np.ndarray
    incidence_deg: float
    cl: float
    cm: float
    cp: np.ndarray
    cp_mid: np.ndarray


@functools.lru_cache(maxsize=64)
def karman_trefftz(
    panels: int, alpha_deg: float, x0: float = -0.1, y0: float = 0.1, tau_deg: float = 10.0
) -> ExactAirfoil:
    """The exact solution; nodes uniform in the circle's angle (clustered at both edges)."""
    b = 1.0
    zc = complex(x0, y0)
    radius = abs(b - zc)
    beta = float(np.arcsin(y0 / radius))
    n = 2.0 - np.deg2rad(tau_deg) / np.pi

    def z(zeta: np.ndarray) -> np.ndarray:
        p, m = (zeta + b) ** n, (zeta - b) ** n
        return np.asarray(n * b * (p + m) / (p - m))

    def dz(zeta: np.ndarray) -> np.ndarray:
        p, m = (zeta + b) ** n, (zeta - b) ** n
        return np.asarray(
            4 * n**2 * b**2 * (zeta - b) ** (n - 1) * (zeta + b) ** (n - 1) / (p - m) ** 2
        )

    te = n * b
    theta_te = -beta
    # the leading edge: the surface point farthest from the trailing edge (coarse, then fine)
    coarse = np.linspace(theta_te - 1e-6, theta_te - 2 * np.pi + 1e-6, 4001)
    k = int(np.argmax(np.abs(z(zc + radius * np.exp(1j * coarse)) - te)))
    fine_le = np.linspace(coarse[max(k - 1, 0)], coarse[min(k + 1, 4000)], 20001)
    dense = z(zc + radius * np.exp(1j * fine_le))
    le = dense[np.argmax(np.abs(dense - te))]
    chord, tilt = abs(te - le), float(np.angle(te - le))
    a = np.deg2rad(alpha_deg)
    gamma = 4 * np.pi * radius * np.sin(a + beta)

    def cp_at(theta: np.ndarray) -> np.ndarray:
        zeta = zc + radius * np.exp(1j * theta)
        dfdz = np.exp(-1j * a) - radius**2 * np.exp(1j * a) / (zeta - zc) ** 2
        dfdz += 1j * gamma / (2 * np.pi * (zeta - zc))
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.asarray(1 - np.abs(dfdz / dz(zeta)) ** 2)

    def to_chord(w: np.ndarray) -> np.ndarray:
        return np.asarray((w - le) / chord * np.exp(-1j * tilt))

    # clockwise from the trailing edge (lower surface first)
    theta = theta_te - 2 * np.pi * np.arange(panels + 1) / panels
    zs = z(zc + radius * np.exp(1j * theta))
    zs[0] = zs[-1] = te
    w = to_chord(zs)
    cp = cp_at(theta)
    # the trailing edge is a stagnation point for tau > 0; for a cusp the speed is finite there
    cp[0] = cp[-1] = cp_at(np.array([theta_te - 1e-7]))[0] if tau_deg == 0 else 1.0
    # exact moment: trapezoid on a fine mesh (the integrand is smooth in theta)
    fine = theta_te - 2 * np.pi * (np.arange(40000) + 0.5) / 40000
    fine_edges = theta_te - 2 * np.pi * np.arange(40001) / 40000
    ze = to_chord(z(zc + radius * np.exp(1j * fine_edges)))
    zm = to_chord(z(zc + radius * np.exp(1j * fine)))
    dzs = np.diff(ze)  # clockwise panel vectors
    normal_l = -dzs.imag + 1j * dzs.real
    force = -cp_at(fine) * normal_l
    arm = zm - 0.25
    moment_ccw = float(np.sum(arm.real * force.imag - arm.imag * force.real))
    return ExactAirfoil(
        nodes=np.column_stack([w.real, w.imag]),
        incidence_deg=float(np.rad2deg(a - tilt)),
        cl=2 * gamma / chord,
        cm=-moment_ccw,
        cp=cp,
        cp_mid=cp_at(0.5 * (theta[:-1] + theta[1:])),
    )


#: Geometry classes of the exact-solution tables: (label, x0, y0, tau_deg)
CASES = (
    ("Joukowski, symmetric, cusp", -0.1, 0.0, 0.0),
    ("Joukowski, cambered, cusp", -0.1, 0.1, 0.0),
    ("Karman-Trefftz, cambered, tau 10 deg", -0.1, 0.1, 10.0),
    ("Karman-Trefftz, thin, tau 5 deg", -0.05, 0.05, 5.0),
    ("Karman-Trefftz, tau 20 deg", -0.1, 0.05, 20.0),
)
