"""Differential geometry of a parametric surface from its partial derivatives.

Small pure numpy functions; every argument is an array of shape (n, 3) (vectors)
or (n,) (scalars), every result likewise. Lengths in mm, curvatures in 1/mm.

Conventions
-----------
* Unit normal ``N = (Su x Sv) / |Su x Sv|``, negated where ``flip`` is true
  (a ``TopAbs_REVERSED`` face), so it points where the B-rep says "outside".
* Second fundamental form ``L = Suu.N, M = Suv.N, Nn = Svv.N`` w.r.t. that normal.
* Gaussian curvature ``K = (L Nn - M^2) / (E G - F^2)`` (independent of the normal's sign).
* Mean curvature ``H = (E Nn - 2 F M + G L) / (2 (E G - F^2))``: positive where the
  surface bends towards ``N`` (a sphere with outward normal has ``H = -1/R``).
* Christoffel symbols of the second kind ``Gamma[k, i, j]`` (k, i, j in {u, v} =
  {0, 1}), ``Gamma^k_ij = g^{kl} (S_ij . S_l)``; the geodesic equation is
  ``x_k'' + Gamma^k_ij x_i' x_j' = 0`` (do Carmo, *Differential Geometry of Curves
  and Surfaces*, 1976, §4-3 and §4-6).
"""

from __future__ import annotations

import numpy as np


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (n, 3) arrays."""
    return np.einsum("...i,...i->...", a, b)


def unit_normal(su: np.ndarray, sv: np.ndarray, flip=False) -> tuple[np.ndarray, np.ndarray]:
    """Unit normal ``Su x Sv / |Su x Sv|`` (negated where ``flip``) and ``|Su x Sv|``.

    Where ``|Su x Sv|`` is zero the normal is returned as zeros; callers decide
    what a degenerate point means (see :class:`wrinkle_cq.geometry.surface.FaceSurface`).
    """
    w = np.cross(su, sv)
    norm = np.linalg.norm(w, axis=-1)
    safe = np.where(norm > 0, norm, 1.0)
    n = w / safe[..., None]
    n = np.where((norm > 0)[..., None], n, 0.0)
    sign = np.where(flip, -1.0, 1.0)
    return n * sign[..., None], norm


def first_fundamental_form(su: np.ndarray, sv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``E = Su.Su, F = Su.Sv, G = Sv.Sv`` (mm^2 per parameter unit^2)."""
    return dot(su, su), dot(su, sv), dot(sv, sv)


def second_fundamental_form(suu, suv, svv, normal) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``L = Suu.N, M = Suv.N, N = Svv.N`` with respect to the given unit normal."""
    return dot(suu, normal), dot(suv, normal), dot(svv, normal)


def gaussian_curvature(E, F, G, L, M, N) -> np.ndarray:
    """``K = (L N - M^2) / (E G - F^2)`` in 1/mm^2."""
    return (L * N - M * M) / (E * G - F * F)


def mean_curvature(E, F, G, L, M, N) -> np.ndarray:
    """``H = (E N - 2 F M + G L) / (2 (E G - F^2))`` in 1/mm (sign: see module doc)."""
    return (E * N - 2.0 * F * M + G * L) / (2.0 * (E * G - F * F))


def christoffel(su, sv, suu, suv, svv) -> np.ndarray:
    """Christoffel symbols of the second kind, shape (n, 2, 2, 2), ``Gamma[:, k, i, j]``.

    ``Gamma^k_ij = g^{kl} (S_ij . S_l)`` with ``g`` the first fundamental form.
    """
    E, F, G = first_fundamental_form(su, sv)
    det = E * G - F * F
    inv = np.empty(E.shape + (2, 2))
    inv[..., 0, 0] = G / det
    inv[..., 0, 1] = -F / det
    inv[..., 1, 0] = -F / det
    inv[..., 1, 1] = E / det
    sij = np.stack([np.stack([suu, suv], axis=-2), np.stack([suv, svv], axis=-2)], axis=-3)  # (n,2,2,3)
    sl = np.stack([su, sv], axis=-2)  # (n, 2, 3)
    proj = np.einsum("...ijc,...lc->...lij", sij, sl)  # (n, l, i, j) = S_ij . S_l
    return np.einsum("...kl,...lij->...kij", inv, proj)
