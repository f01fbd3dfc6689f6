"""NeuralFoil as a fast viscous model: cl, cd, cm and a confidence for any airfoil, in milliseconds.

NeuralFoil (Sharpe & Hansman 2025; the ``neuralfoil`` package, pure NumPy, installed with
``pip install 'morphq[neuralfoil]'``) is a set of neural networks trained on tens of millions of
XFOIL runs. Its input is the airfoil's Kulfan (CST) parameterisation, 8 weights per surface, a
leading-edge weight and the trailing-edge thickness, with the angle of attack, the Reynolds
number and the transition settings (N_crit, default 9, and forced transition x/c on each
surface, default 1: free); its output the viscous coefficients, the transition points and an
``analysis_confidence`` in [0, 1].

How morphq uses it
------------------
* **Every airfoil morphq can describe.** A NACA state (t, m, p) is turned into the same
  cosine-spaced nodes the panel methods use (:func:`morphq.aero.naca.naca4_nodes`, the
  configured panels and trailing edge); a coordinate file into its checked, normalised nodes.
  The Kulfan parameters are fitted to those nodes **once per shape** and cached
  (:class:`KulfanCache`), exactly as NeuralFoil's ``get_aero_from_coordinates`` does it
  (aerosandbox's normalisation, then its least-squares ``to_kulfan_airfoil``); the fit's
  largest deviation from the nodes is kept (:attr:`KulfanFit.fit_error`) and a warning is
  given above :data:`FIT_WARN` of the chord. The results are in the frame of the nodes, as
  NeuralFoil's own ``get_aero_from_airfoil`` gives them: the angle of attack is measured from
  their x axis (a coordinate file's own, :mod:`morphq.aero.coords`), cm is about (0.25, 0).
* **The network** is ``neuralfoil.get_aero_from_kulfan_parameters`` with the model size
  :data:`MODEL_SIZE`, batched over every requested state at once.
* **Transition.** ``ncrit``, ``xtr_top`` and ``xtr_bottom`` (``aero.ncrit``, ``aero.xtr_top``,
  ``aero.xtr_bottom``; XFOIL's ``VPAR N`` and ``XTR``) are passed to the network unchanged as
  its ``n_crit``, ``xtr_upper`` and ``xtr_lower``, exactly as ``get_aero_from_coordinates``
  passes them; its ``Top_Xtr`` and ``Bot_Xtr`` (x/c of the upper and lower transition points)
  are returned unchanged beside the coefficients. Both are in the chord of NeuralFoil's
  normalised shape (the same as morphq's for a NACA section or a file with its leading edge at
  (0, 0) and unit chord).
* **Mach number.** NeuralFoil 0.3 is incompressible. A Mach number ``M`` in [0,
  :data:`MAX_MACH`] applies the Prandtl-Glauert rule to its lift and moment (cl and cm divided
  by sqrt(1 - M^2)); drag is left as it is. Beyond 0.5 the drag rise and the shock-induced
  changes that this rule ignores begin on the thicker sections, so higher values are refused.
* **Confidence.** ``analysis_confidence`` (NeuralFoil's own estimate, near 1 inside its
  training distribution, falling towards 0 outside it or near stall) is returned beside the
  coefficients (:attr:`morphq.aero.model.Coefficients.confidence`).

References
----------
Sharpe & Hansman, "NeuralFoil: An Airfoil Aerodynamics Analysis Tool Using Physics-Informed
Machine Learning", 2025, arXiv:2503.16323. Kulfan, "Universal Parametric Geometry
Representation Method", J. Aircraft 45(1), 2008.
"""

from __future__ import annotations

import hashlib
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_range
from morphq.aero.config import AeroConfig

__all__ = [
    "FIT_WARN",
    "MAX_MACH",
    "MODEL_SIZE",
    "KulfanCache",
    "KulfanFit",
    "NeuralFoilMissing",
    "fit_kulfan",
    "neuralfoil_coefficients",
    "neuralfoil_nodes",
]

#: NeuralFoil network used (its own default).
MODEL_SIZE = "xlarge"
#: Highest Mach number accepted (Prandtl-Glauert on a subsonic section).
MAX_MACH = 0.5
#: Warn (once per cache) when a Kulfan fit deviates from the nodes by more than this (chords);
#: NACA 4-digit sections of the whole parameter range fit within 2.2e-3 (t = 30 %, m = 9.5 %).
FIT_WARN = 5e-3

_INSTALL = "pip install 'morphq[neuralfoil]'"


class NeuralFoilMissing(ModuleNotFoundError, ValueError):
    """The neuralfoil package is not installed (a ValueError too: one line in the CLI)."""


def _neuralfoil() -> Any:
    try:
        import neuralfoil
    except ImportError:
        raise NeuralFoilMissing(
            f"the neuralfoil model needs the neuralfoil package, which is not installed: "
            f"{_INSTALL}",
            name="neuralfoil",
        ) from None
    return neuralfoil


@dataclass(frozen=True)
class KulfanFit:
    """NeuralFoil's parameterisation of one shape, with the frame it was fitted in.

    The fit is made, as NeuralFoil's ``get_aero_from_coordinates`` makes it, on the shape
    normalised by aerosandbox (leading edge at its own definition, unit chord); the rotation,
    translation and scale that normalisation applied are kept to bring the results back to
    morphq's frame (angle of attack from morphq's chord line, cm about its (0.25, 0)).

    Attributes
    ----------
    upper_weights, lower_weights : ndarray, shape (8,)
        CST weights of each surface, from the leading to the trailing edge.
    leading_edge_weight : float
        Kulfan's leading-edge modification.
    te_thickness : float
        Trailing-edge thickness, chords.
    delta_alpha : float
        Degrees added to morphq's angle of attack (the normalisation's rotation).
    scale : float
        The normalisation's scale factor (the Reynolds number is divided by it).
    x_qc, y_qc : float
        Offsets of morphq's quarter-chord point, for the moment transfer.
    fit_error : float
        Largest vertical distance between the normalised nodes and the fitted surfaces, chords.
    """

    upper_weights: NDArray[np.float64]
    lower_weights: NDArray[np.float64]
    leading_edge_weight: float
    te_thickness: float
    delta_alpha: float
    scale: float
    x_qc: float
    y_qc: float
    fit_error: float


def _cst_surface(
    x: NDArray[np.float64], weights: NDArray[np.float64], le_weight: float, te: float
) -> NDArray[np.float64]:
    """z of one CST surface at ``x`` (class N1 = 0.5, N2 = 1; Bernstein shape; LEM term)."""
    from scipy.special import comb

    n = len(weights) - 1
    xc = np.clip(x, 0.0, 1.0)
    k = np.arange(n + 1)
    bern = comb(n, k)[None, :] * xc[:, None] ** k * (1 - xc[:, None]) ** (n - k)
    shape = bern @ weights
    lem = le_weight * xc * (1 - xc) ** (len(weights) + 0.5)
    return np.asarray(np.sqrt(xc) * (1 - xc) * shape + lem + xc * te)


def fit_kulfan(nodes: ArrayLike) -> KulfanFit:
    """Fit NeuralFoil's Kulfan parameters to a normalised contour.

    Parameters
    ----------
    nodes : array_like, shape (n + 1, 2)
        Clockwise from the lower trailing edge (morphq's order), unit chord, leading edge at
        (0, 0).

    Returns
    -------
    KulfanFit

    Raises
    ------
    NeuralFoilMissing
        If neuralfoil (with its aerosandbox) is not installed.
    ValueError
        If the least-squares fit fails.
    """
    _neuralfoil()
    import aerosandbox as asb

    xy = np.asarray(nodes, dtype=np.float64)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        norm = asb.Airfoil(name="morphq", coordinates=xy[::-1]).normalize(return_dict=True)
        kulfan = norm["airfoil"].to_kulfan_airfoil(
            n_weights_per_side=8, normalize_coordinates=False
        )
    delta = float(norm["rotation_angle"])
    scale = float(norm["scale_factor"])
    x_qc = -float(norm["x_translation"]) + 0.25 * np.cos(np.deg2rad(delta)) / scale - 0.25
    y_qc = -float(norm["y_translation"]) + 0.25 * np.sin(np.deg2rad(-delta)) / scale
    if not all(
        np.all(np.isfinite(np.asarray(v, dtype=np.float64)))
        for v in kulfan.kulfan_parameters.values()
    ):
        raise ValueError("NeuralFoil's Kulfan fit failed on this airfoil (non-finite weights)")
    up = np.asarray(kulfan.upper_weights, dtype=np.float64).reshape(-1)
    low = np.asarray(kulfan.lower_weights, dtype=np.float64).reshape(-1)
    lew, te = float(kulfan.leading_edge_weight), float(kulfan.TE_thickness)
    shape = np.asarray(norm["airfoil"].coordinates, dtype=np.float64)  # Selig order
    le = int(np.argmin(shape[:, 0]))
    upper, lower = shape[: le + 1], shape[le:]
    err = max(
        float(np.max(np.abs(upper[:, 1] - _cst_surface(upper[:, 0], up, lew, te / 2)))),
        float(np.max(np.abs(lower[:, 1] - _cst_surface(lower[:, 0], low, lew, -te / 2)))),
    )
    return KulfanFit(up, low, lew, te, delta, scale, x_qc, y_qc, err)


class KulfanCache:
    """Kulfan fits by shape, so that each shape is fitted once (picklable).

    Examples
    --------
    >>> cache = KulfanCache()
    >>> len(cache)
    0
    """

    def __init__(self) -> None:
        self._fits: dict[str, KulfanFit] = {}
        self._warned = False

    def __len__(self) -> int:
        return len(self._fits)

    def get(self, nodes: NDArray[np.float64]) -> KulfanFit:
        """The fit of ``nodes``, computed on first use."""
        key = hashlib.sha256(np.ascontiguousarray(nodes, dtype=np.float64).tobytes()).hexdigest()
        fit = self._fits.get(key)
        if fit is None:
            fit = fit_kulfan(nodes)
            if fit.fit_error > FIT_WARN and not self._warned:
                self._warned = True
                warnings.warn(
                    f"NeuralFoil's 8-weight Kulfan fit departs from this airfoil by "
                    f"{fit.fit_error:.2g} chords (more than {FIT_WARN:g}): its results describe "
                    "a slightly different shape (said once)",
                    stacklevel=3,
                )
            self._fits[key] = fit
        return fit


def neuralfoil_nodes(
    fits: list[KulfanFit],
    which: NDArray[np.intp],
    alpha: NDArray[np.float64],
    flow: AeroConfig,
) -> NDArray[np.float64]:
    """NeuralFoil on many (shape, angle) cases in one batched call.

    Parameters
    ----------
    fits : list of KulfanFit
        The distinct shapes.
    which : ndarray of int, shape (n,)
        The shape of each case.
    alpha : ndarray, shape (n,)
        Angles of attack, degrees.
    flow : AeroConfig
        Its ``reynolds`` (> 0), ``mach`` (in [0, :data:`MAX_MACH`]: Prandtl-Glauert on cl and
        cm), ``ncrit`` (e^n amplification ratio of free transition, NeuralFoil's ``n_crit``)
        and ``xtr_top``, ``xtr_bottom`` (forced transition x/c of the upper and lower surface,
        1: free; NeuralFoil's ``xtr_upper``, ``xtr_lower``), checked by the configuration.

    Returns
    -------
    ndarray, shape (n, 7)
        Columns cl, cl (again, for cl_pressure), cm (c/4), cd, confidence, and NeuralFoil's
        transition points x/c: top (``Top_Xtr``), bottom (``Bot_Xtr``).
    """
    nf = _neuralfoil()
    check_range("reynolds", flow.reynolds, 0.0, 1e9, low_open=True)
    check_range("mach", flow.mach, 0.0, MAX_MACH)
    n = int(alpha.shape[0])
    out = np.full((n, 7), np.nan)
    if n == 0:
        return out
    kp = {
        "upper_weights": np.stack([fits[g].upper_weights for g in which], axis=1),
        "lower_weights": np.stack([fits[g].lower_weights for g in which], axis=1),
        "leading_edge_weight": np.array([fits[g].leading_edge_weight for g in which]),
        "TE_thickness": np.array([fits[g].te_thickness for g in which]),
    }
    delta = np.array([fits[g].delta_alpha for g in which])
    scale = np.array([fits[g].scale for g in which])
    x_qc = np.array([fits[g].x_qc for g in which])
    y_qc = np.array([fits[g].y_qc for g in which])
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        res = nf.get_aero_from_kulfan_parameters(
            kp,
            alpha=np.asarray(alpha, dtype=np.float64) + delta,
            Re=float(flow.reynolds) / scale,
            n_crit=float(flow.ncrit),
            xtr_upper=float(flow.xtr_top),
            xtr_lower=float(flow.xtr_bottom),
            model_size=MODEL_SIZE,
        )
    cl = np.asarray(res["CL"], dtype=np.float64).reshape(-1)
    cd = np.asarray(res["CD"], dtype=np.float64).reshape(-1)
    cm = np.asarray(res["CM"], dtype=np.float64).reshape(-1) - cl * x_qc + cd * y_qc
    beta = np.sqrt(1.0 - flow.mach**2)  # Prandtl-Glauert
    cl, cm = cl / beta, cm / beta
    conf = np.asarray(res["analysis_confidence"], dtype=np.float64).reshape(-1)
    out[:, 0], out[:, 1], out[:, 2], out[:, 3], out[:, 4] = cl, cl, cm, cd, conf
    out[:, 5] = np.asarray(res["Top_Xtr"], dtype=np.float64).reshape(-1)
    out[:, 6] = np.asarray(res["Bot_Xtr"], dtype=np.float64).reshape(-1)
    out[~np.all(np.isfinite(out), axis=1)] = np.nan  # never pass a non-finite value on
    return out


def neuralfoil_coefficients(
    rows: ArrayLike, config: AeroConfig, *, cache: KulfanCache | None = None
) -> NDArray[np.float64]:
    """NeuralFoil coefficients of validated NACA states, one Kulfan fit per geometry.

    Parameters
    ----------
    rows : array_like, shape (n, 4)
        Validated states (thickness %, camber %, camber position %, incidence deg).
    config : AeroConfig
        Its ``panels`` (of the NACA nodes the Kulfan parameters are fitted to),
        ``closed_trailing_edge``, ``naca_style`` (:func:`morphq.aero.sections.naca4_groups`)
        and the flow (:func:`neuralfoil_nodes`).
    cache : KulfanCache or None
        Fits kept between calls (:class:`morphq.aero.model.AeroModel` keeps one).

    Returns
    -------
    ndarray, shape (n, 5)
        Columns cl, cl_pressure (= cl), cm, cd, confidence.

    Examples
    --------
    >>> cfg = AeroConfig(model="neuralfoil", reynolds=1e6)
    >>> out = neuralfoil_coefficients([[12, 2, 40, 2.0]], cfg)  # doctest: +SKIP
    >>> round(float(out[0, 0]), 2)  # doctest: +SKIP
    0.46
    """
    from morphq.aero.sections import naca4_groups

    r = np.asarray(rows, dtype=np.float64).reshape(-1, 4)
    if r.shape[0] == 0:
        return np.full((0, 5), np.nan)
    store = KulfanCache() if cache is None else cache
    r, which, nodes = naca4_groups(r, config.panels, config.closed_trailing_edge, config.naca_style)
    fits = [store.get(nodes[g]) for g in range(nodes.shape[0])]
    return neuralfoil_nodes(fits, which, r[:, 3], config)[:, :5]
