"""Canonical system and basis functions of the forcing term.

Canonical system (shared by position and orientation): ``τ ṡ = −α s``, ``s(0) = 1``,
exact solution ``s(t) = exp(−α t / τ)``. Forcing term per dimension
``f(s) = s · Σᵢ wᵢ ψᵢ(s) / Σᵢ ψᵢ(s)``, i = 0..N.

Bases (centres ``cᵢ = exp(−α i / N)``, evenly spaced in time):

* ``"mollifier"`` (Ginesi, Sansonetto, Fiorini 2019): ``ψᵢ(s) = exp(−1 / (1 − r²))`` for
  ``r = |aᵢ (s − cᵢ)| < 1``, else 0; ``aᵢ = 1/|cᵢ − cᵢ₋₁|``, ``a₀ = a₁``. Compact support.
* ``"gaussian"`` (Ijspeert et al. 2013): ``ψᵢ(s) = exp(−hᵢ (s − cᵢ)²)``, ``hᵢ = 1/(cᵢ₊₁ − cᵢ)²``
  (last width repeated), so neighbours cross at about exp(−1/4).

Where no basis covers ``s`` (mollifier, just after ``t = τ``) the ratio Σwψ/Σψ is continued
by its limit at the edge of the last support, ``w_N``: so ``f = s · w_N`` keeps balancing the
``−K (g − x0) s`` term of the transformation system and the motion settles on g without the
jump a cut-off to zero would give.
"""

from __future__ import annotations

import numpy as np

from autosurg.world import InputError

BASES: tuple[str, ...] = ("gaussian", "mollifier")
BASIS_CODES: dict[str, int] = {"gaussian": 0, "mollifier": 1}


def phase(t: np.ndarray | float, alpha: float, tau: float = 1.0) -> np.ndarray:
    """Canonical-system phase ``s = exp(−α t / τ)``."""
    return np.exp(-alpha * np.asarray(t, dtype=float) / tau)


def basis_parameters(n_bases: int, alpha: float, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """Centres and widths of ``n_bases`` (= N + 1) basis functions.

    Returns
    -------
    centres : array, shape (n_bases,), decreasing from 1 to exp(−α)
    widths : array, shape (n_bases,); ``aᵢ`` for mollifiers, ``hᵢ`` for Gaussians
    """
    if kind not in BASES:
        raise InputError(f"basis: expected one of {', '.join(BASES)}, got {kind!r}.")
    if not isinstance(n_bases, (int, np.integer)) or n_bases < 2:
        raise InputError(f"n_bases: expected an integer >= 2, got {n_bases!r}.")
    if not np.isfinite(alpha) or alpha <= 0:
        raise InputError(f"alpha: expected a positive number, got {alpha!r}.")
    N = n_bases - 1
    centres = np.exp(-alpha * np.arange(n_bases) / N)
    gaps = np.abs(np.diff(centres))
    if kind == "mollifier":
        widths = np.empty(n_bases)
        widths[1:] = 1.0 / gaps
        widths[0] = widths[1]
    else:
        widths = np.empty(n_bases)
        widths[:-1] = 1.0 / gaps**2
        widths[-1] = widths[-2]
    return centres, widths


def basis_values(s: np.ndarray, centres: np.ndarray, widths: np.ndarray, kind: str) -> np.ndarray:
    """ψᵢ(s) for every phase value, shape (n,) -> (n, n_bases)."""
    s = np.atleast_1d(np.asarray(s, dtype=float))[:, None]
    if kind == "mollifier":
        r2 = (widths * (s - centres)) ** 2
        inside = r2 < 1.0
        out = np.zeros_like(r2)
        out[inside] = np.exp(-1.0 / (1.0 - r2[inside]))
        return out
    return np.exp(-widths * (s - centres) ** 2)


def design_matrix(s: np.ndarray, centres: np.ndarray, widths: np.ndarray, kind: str) -> np.ndarray:
    """Regressors of the forcing term: ``Φ[k, i] = s_k ψᵢ(s_k) / Σⱼ ψⱼ(s_k)``, shape (n, n_bases).

    Rows where no basis covers s get ``s`` on the last basis (the limit at its support's edge).
    """
    psi = basis_values(s, centres, widths, kind)
    total = psi.sum(axis=1, keepdims=True)
    uncovered = total[:, 0] <= 0
    psi[uncovered, -1] = 1.0
    total[uncovered] = 1.0
    s = np.atleast_1d(np.asarray(s, dtype=float))[:, None]
    return s * psi / total


def forcing(s: np.ndarray, weights: np.ndarray, centres: np.ndarray, widths: np.ndarray, kind: str) -> np.ndarray:
    """Forcing term ``f(s)``, phases shape (n,), weights (n_bases, d) -> (n, d)."""
    return design_matrix(s, centres, widths, kind) @ weights
