"""Volumetric obstacles: superquadric isopotentials and the repulsive potentials around them.

Isopotential of a superquadric with centre ``c``, semi-axes ``a`` and exponents ``n`` (d dims):
``C(x) = Σᵢ ((xᵢ − cᵢ) / aᵢ)^(2nᵢ) − 1`` (C = 0 on the surface, > 0 outside). Its gradient and
(diagonal) Hessian are ``∂ᵢC = 2nᵢ uᵢ^(2nᵢ−1) / aᵢ``, ``∂ᵢᵢC = 2nᵢ(2nᵢ−1) uᵢ^(2nᵢ−2) / aᵢ²``,
``uᵢ = (xᵢ − cᵢ)/aᵢ``.

Potentials (Ginesi et al., ICAR 2019; JIRS 2021) and their coupling ``φ = −∇ₓU``, which is
added to the right-hand side of the DMP's ``τ v̇`` equation:

* static: ``U = A exp(−η C) / C``; ``∇U = −A e^(−ηC) (ηC + 1) / C² · ∇C``.
* dynamic: ``U = λ (−cos θ)^β ‖v‖ / C^η`` when ``cos θ = ∇C·v / (‖∇C‖ ‖v‖) < 0`` (moving
  towards the obstacle), else 0. With ``ĝ = ∇C/‖∇C‖``, ``v̂ = v/‖v‖``, H the Hessian of C:
  ``∇ₓ cos θ = H (v̂ − cos θ ĝ) / ‖∇C‖`` and
  ``∇U = λ ‖v‖ C^(−η) [ −β (−cos θ)^(β−1) ∇cos θ − η (−cos θ)^β ∇C / C ]``.
  (Derived here for any η; the tests check it against finite differences.)

Inside or on the surface (C <= :data:`C_MIN`) C is clamped to ``C_MIN`` so the coupling stays
finite and pushes outwards. A peg is a vertical cylinder: a superquadric with exponent 1
(ellipse) in x and y and a large exponent along z, standing on the board (``peg_obstacle``).

The kernels take obstacles packed as arrays (see :func:`pack`): ``centres (m, d)``,
``axes (m, d)``, ``exponents (m, d)`` and ``params (m, 4) = [kind, A or λ, η, β]`` with
kind 0 static, 1 dynamic. Moving obstacles: pass their current centres at every step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from autosurg.world import InputError
from autosurg.world.scene import PEG_HEIGHT, PEG_RADIUS

#: Isopotential values below this are clamped (inside or touching the obstacle).
C_MIN = 1e-3
STATIC, DYNAMIC = 0, 1


@dataclass(frozen=True)
class Superquadric:
    """A superquadric obstacle and the potential around it.

    Attributes
    ----------
    centre, axes, exponents : array, shape (d,); semi-axes > 0 (m), integer-valued exponents >= 1
    kind : "static" or "dynamic"
    strength : A (static) or λ (dynamic)
    eta : η of the potential
    beta : β of the dynamic potential (ignored by the static one)
    """

    centre: np.ndarray
    axes: np.ndarray
    exponents: np.ndarray
    kind: str = "static"
    strength: float = 1.0
    eta: float = 1.0
    beta: float = 2.0

    def __post_init__(self) -> None:
        c = np.asarray(self.centre, dtype=float).reshape(-1)
        a = np.asarray(self.axes, dtype=float).reshape(-1)
        n = np.asarray(self.exponents, dtype=float).reshape(-1)
        if not (c.shape == a.shape == n.shape) or c.size == 0:
            raise InputError(
                f"obstacle: centre, axes and exponents must have one equal length, got {c.shape}, {a.shape}, {n.shape}."
            )
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(a)) and np.all(np.isfinite(n))):
            raise InputError("obstacle: centre, axes and exponents must be finite.")
        if np.any(a <= 0):
            raise InputError(f"obstacle: semi-axes must be positive, got {a.tolist()}.")
        if np.any(n < 1) or np.any(n != np.round(n)):
            raise InputError(f"obstacle: exponents must be integers >= 1, got {n.tolist()}.")
        if self.kind not in ("static", "dynamic"):
            raise InputError(f"obstacle: kind must be static or dynamic, got {self.kind!r}.")
        for name in ("strength", "eta", "beta"):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise InputError(f"obstacle: {name} must be a positive number, got {v!r}.")
        object.__setattr__(self, "centre", c)
        object.__setattr__(self, "axes", a)
        object.__setattr__(self, "exponents", n)

    def isopotential(self, x: np.ndarray) -> np.ndarray:
        """C(x), points shape (..., d) -> (...)."""
        return isopotential(np.asarray(x, dtype=float), self.centre, self.axes, self.exponents)

    def potential(self, x: np.ndarray, v: np.ndarray | None = None) -> float:
        """U at one point (d,) (and velocity (d,) for the dynamic potential)."""
        x = np.asarray(x, dtype=float)
        C = max(float(self.isopotential(x)), C_MIN)
        if self.kind == "static":
            return float(self.strength * np.exp(-self.eta * C) / C)
        if v is None:
            raise InputError("obstacle: the dynamic potential needs the velocity.")
        v = np.asarray(v, dtype=float)
        g = _grad_c(x, self.centre, self.axes, self.exponents)
        nv, ng = np.linalg.norm(v), np.linalg.norm(g)
        if nv < 1e-12 or ng < 1e-12:
            return 0.0
        cos = float(g @ v) / (ng * nv)
        if cos >= 0:
            return 0.0
        return float(self.strength * (-cos) ** self.beta * nv / C**self.eta)

    def coupling(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """φ = −∇ₓU at one point, shape (d,)."""
        return coupling(np.asarray(x, float)[None], np.asarray(v, float)[None], *pack([self]))[0]


def isopotential(x: np.ndarray, centre: np.ndarray, axes: np.ndarray, exponents: np.ndarray) -> np.ndarray:
    """Superquadric isopotential ``C = Σ ((x − c)/a)^(2n) − 1`` over the last axis."""
    u = (x - centre) / axes
    return np.sum(u ** (2 * exponents), axis=-1) - 1.0


def _grad_c(x: np.ndarray, centre: np.ndarray, axes: np.ndarray, exponents: np.ndarray) -> np.ndarray:
    u = (x - centre) / axes
    return 2 * exponents * u ** (2 * exponents - 1) / axes


def peg_obstacle(
    position_xy: np.ndarray | tuple[float, float],
    radius: float = PEG_RADIUS,
    height: float = PEG_HEIGHT,
    *,
    margin: float = 0.004,
    kind: str = "static",
    strength: float | None = None,
    eta: float = 1.0,
    beta: float = 2.0,
    z_exponent: int = 4,
) -> Superquadric:
    """A peg (vertical cylinder standing on the board at z = 0) as a superquadric obstacle.

    Parameters
    ----------
    position_xy : (2,), world frame, m
    radius, height : of the peg, m (defaults: the scene's pegs)
    margin : m, added to the radius and to the height: the clearance the tool must keep
        (the jaw and a held ring are wider than the tool-tip point the DMP moves)
    kind, eta, beta : potential, see :class:`Superquadric`
    strength : A or λ; the default scales with the obstacle so that the repulsion is a few
        m/s² at a tenth of a radius from the surface
    z_exponent : n_z; larger means a flatter top (the board side is never reached)

    Returns
    -------
    Superquadric, centre ``(x, y, (height + margin)/2)``, semi-axes
    ``(radius + margin, radius + margin, (height + margin)/2)``, exponents ``(1, 1, z_exponent)``.
    """
    xy = np.asarray(position_xy, dtype=float).reshape(-1)
    if xy.shape != (2,) or not np.all(np.isfinite(xy)):
        raise InputError(f"peg_obstacle: expected a finite (x, y) position, got {position_xy!r}.")
    if not (radius > 0 and height > 0 and margin >= 0):
        raise InputError(
            f"peg_obstacle: radius and height must be positive and margin >= 0, got {radius}, {height}, {margin}."
        )
    a_xy = radius + margin
    half_h = 0.5 * (height + margin)
    if strength is None:
        strength = 0.5 if kind == "static" else 2.0
    return Superquadric(
        centre=np.array([xy[0], xy[1], half_h]),
        axes=np.array([a_xy, a_xy, half_h]),
        exponents=np.array([1.0, 1.0, float(z_exponent)]),
        kind=kind,
        strength=strength,
        eta=eta,
        beta=beta,
    )


def pegs_as_obstacles(pegs: dict[str, tuple[float, float]], **kwargs: object) -> list[Superquadric]:
    """One :func:`peg_obstacle` per entry of a ``{name: (x, y)}`` mapping (e.g. ``DEFAULT_PEGS``)."""
    return [peg_obstacle(xy, **kwargs) for xy in pegs.values()]  # type: ignore[arg-type]


def pack(
    obstacles: list[Superquadric] | tuple[Superquadric, ...] | None, d: int | None = None
) -> tuple[np.ndarray, ...]:
    """Arrays the kernels take: centres, axes, exponents (m, d) and params (m, 4)."""
    obstacles = list(obstacles or [])
    if d is None:
        d = obstacles[0].centre.shape[0] if obstacles else 3
    for i, ob in enumerate(obstacles):
        if not isinstance(ob, Superquadric):
            raise InputError(f"obstacles[{i}]: expected a Superquadric, got {type(ob).__name__}.")
        if ob.centre.shape[0] != d:
            raise InputError(f"obstacles[{i}]: expected {d} dimensions, got {ob.centre.shape[0]}.")
    m = len(obstacles)
    centres = np.array([o.centre for o in obstacles]).reshape(m, d)
    axes = np.array([o.axes for o in obstacles]).reshape(m, d)
    exps = np.array([o.exponents for o in obstacles]).reshape(m, d)
    params = np.array(
        [[STATIC if o.kind == "static" else DYNAMIC, o.strength, o.eta, o.beta] for o in obstacles]
    ).reshape(m, 4)
    return centres, axes, exps, params


def coupling(
    x: np.ndarray, v: np.ndarray, centres: np.ndarray, axes: np.ndarray, exponents: np.ndarray, params: np.ndarray
) -> np.ndarray:
    """Total coupling ``φ = −Σ ∇ₓU`` of all obstacles at n points (plain NumPy path).

    Parameters
    ----------
    x, v : array, shape (n, d); positions and velocities
    centres, axes, exponents, params : packed obstacles (:func:`pack`)

    Returns
    -------
    phi : array, shape (n, d)
    """
    x = np.asarray(x, dtype=float)
    v = np.asarray(v, dtype=float)
    out = np.zeros_like(x)
    for j in range(centres.shape[0]):
        kind, strength, eta, beta = params[j]
        n = exponents[j]
        u = (x - centres[j]) / axes[j]
        C = np.maximum(np.sum(u ** (2 * n), axis=-1) - 1.0, C_MIN)
        g = 2 * n * u ** (2 * n - 1) / axes[j]
        if kind == STATIC:
            mag = strength * np.exp(-eta * C) * (eta * C + 1.0) / C**2
            out += mag[:, None] * g
            continue
        H = 2 * n * (2 * n - 1) * u ** (2 * n - 2) / axes[j] ** 2
        nv = np.linalg.norm(v, axis=-1)
        ng = np.linalg.norm(g, axis=-1)
        ok = (nv > 1e-12) & (ng > 1e-12)
        safe_nv = np.where(ok, nv, 1.0)
        safe_ng = np.where(ok, ng, 1.0)
        cos = np.where(ok, np.sum(g * v, axis=-1) / (safe_ng * safe_nv), 0.0)
        active = ok & (cos < 0)
        mc = np.where(active, -cos, 0.0)
        vhat = v / safe_nv[:, None]
        ghat = g / safe_ng[:, None]
        dcos = H * (vhat - cos[:, None] * ghat) / safe_ng[:, None]
        pre = strength * nv * C ** (-eta)
        grad_u = pre[:, None] * (
            -beta * (mc ** (beta - 1))[:, None] * dcos - eta * (mc**beta)[:, None] * g / C[:, None]
        )
        out -= np.where(active[:, None], grad_u, 0.0)
    return out
