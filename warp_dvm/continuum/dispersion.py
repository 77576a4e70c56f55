"""The vertical transport coefficients of a gyrotactic active Brownian sphere (generalized
Taylor dispersion: Pedley and Kessler 1990, Bees and Hill 1997).

A swimmer's orientation p obeys Eq. 5 of the paper: rotational diffusion D_R (so that without a
torque <p(t).p(0)> = exp(-2 D_R t)) and a gyrotactic torque of time tau_G toward ``up``. For the
vertical component x = up.p the backward operator of that motion is

    G g = D_R [(1 - x^2) g'' - 2 x g'] + (1 / tau_G) (1 - x^2) g',

whose stationary law is proportional to exp(lambda x), lambda = 1 / (D_R tau_G) (the paper's
lambda = Pe sigma / (tau_G u0)). Over times long against tau_G a swimmer then drifts up at
u0 <x> = u0 (coth lambda - 1 / lambda) and spreads in depth with

    D_zz = u0^2 int_0^inf <dx(t) dx(0)> dt = u0^2 <(x - <x>) g>,   -G g = x - <x>.

In Legendre polynomials G is tridiagonal, since (1 - x^2) P_n'' - 2 x P_n' = -n (n + 1) P_n and
(1 - x^2) P_n' = n (n + 1) / (2 n + 1) (P_{n-1} - P_{n+1}), so g is one banded solve.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from scipy.linalg import solve_banded
from scipy.special import ive

#: Legendre modes of g beyond 2 lambda: the coefficients then fall off faster than geometrically.
_EXTRA_MODES = 40
#: Above this lambda the orientation is a narrow cap about ``up``, and the asymptote
#: u0^2 tau_G / (2 lambda^2) (1 + 1 / lambda) is within 2e-6 of the Legendre sum (which loses
#: float64 digits beyond lambda ~ 2e3).
_LARGE_LAMBDA = 1000.0


def langevin(lam: float) -> float:
    """<up.p> = coth(lambda) - 1 / lambda (0 at lambda = 0), the stationary mean alignment."""
    if lam < 1e-4:
        return lam / 3.0
    if lam > 50.0:
        return 1.0 - 1.0 / lam
    return 1.0 / math.tanh(lam) - 1.0 / lam


def dispersion(pe: float, tau_g: float | None, u0: float = 1.0, sigma: float = 1.0) -> tuple[float, float]:
    """(<up.p>, D_zz) of a swimmer of speed ``u0``, Peclet number ``pe`` (D_R = u0 / (pe sigma))
    and gyrotactic time ``tau_g`` (None: no torque): the mean upward alignment and the vertical
    dispersion [sigma^2 / tau_G] of its swimming u0 p over times long against tau_G and 1 / D_R.

    Limits: no torque, D_zz = u0^2 / (6 D_R); lambda -> 0, the same; lambda -> infinity,
    D_zz -> u0^2 tau_G / (2 lambda^2) (x relaxes at 2 / tau_G with variance 1 / lambda^2)."""
    d_r = u0 / (pe * sigma)
    if tau_g is None:
        return 0.0, u0**2 / (6.0 * d_r)
    lam = 1.0 / (d_r * tau_g)
    mean = langevin(lam)
    if lam > _LARGE_LAMBDA:
        # x = 1 - theta^2 / 2 with theta a 2-D Ornstein-Uhlenbeck vector of rate 1 / tau_G (small
        # angles): Var(x) = 1 / lambda^2 and theta^2 relaxes at 2 / tau_G; the 1 / lambda is the
        # first correction, fitted to the Legendre sum at lambda = 1e2..1e3
        return mean, u0**2 * tau_g / (2.0 * lam**2) * (1.0 + 1.0 / lam)
    n_modes = int(2 * lam) + _EXTRA_MODES
    n = np.arange(1, n_modes + 1, dtype=np.float64)
    couple = n * (n + 1) / (2 * n + 1)  # (1 - x^2) P_n' = couple_n (P_{n-1} - P_{n+1})
    # -G in the basis P_1..P_N, banded (the P_0 row is the solvability condition, met by x - <x>)
    banded = np.zeros((3, n_modes))
    banded[0, 1:] = -couple[1:] / tau_g  # the coefficient of a_{j+1} in row j
    banded[1] = d_r * n * (n + 1)
    banded[2, :-1] = couple[:-1] / tau_g  # of a_{j-1} in row j
    rhs = np.zeros(n_modes)
    rhs[0] = 1.0  # x - <x> = P_1 - <x> P_0
    a = solve_banded((1, 1), banded, rhs)
    return mean, float(u0**2 * _centred_moments(lam, mean, n_modes) @ a)


def _centred_moments(lam: float, mean: float, n_modes: int) -> np.ndarray:
    """<(x - <x>) P_n> for n = 1..N under exp(lambda x): int exp(lambda x) P_n = 2 i_n(lambda) (the
    modified spherical Bessel function), so <P_n> = I_{n+1/2}(lambda) / I_{1/2}(lambda), and
    x P_n = ((n + 1) P_{n+1} + n P_{n-1}) / (2 n + 1)."""
    k = np.arange(n_modes + 2, dtype=np.float64)
    p = ive(k + 0.5, lam) / ive(0.5, lam)  # <P_0> .. <P_{N+1}>, exp-scaled alike
    n = k[1:-1]
    return ((n + 1) * p[2:] + n * p[:-2]) / (2 * n + 1) - mean * p[1:-1]


def _langevin_torch(lam: torch.Tensor) -> torch.Tensor:
    """coth(lambda) - 1 / lambda, as :func:`langevin`, differentiable (each branch evaluated where
    it is finite)."""
    small = lam < 1e-4
    safe = torch.where(small, torch.ones_like(lam), lam)
    return torch.where(small, lam / 3.0, 1.0 / torch.tanh(safe) - 1.0 / safe)


def dispersion_torch(pe: torch.Tensor, tau_g: torch.Tensor | None, u0: torch.Tensor,
                     sigma: float = 1.0) -> tuple[torch.Tensor, torch.Tensor]:
    """:func:`dispersion` for (batch,) tensors, differentiable in ``pe``, ``tau_g`` and ``u0``: the
    same Legendre solve (``torch.linalg.solve``, batched at the largest lambda's mode count) and the
    same large-lambda asymptote."""
    pe, u0 = torch.as_tensor(pe), torch.as_tensor(u0)
    dtype = torch.promote_types(pe.dtype, torch.float64)
    pe, u0 = pe.to(dtype), u0.to(dtype)
    d_r = u0 / (pe * sigma)
    if tau_g is None:
        return torch.zeros_like(d_r), u0**2 / (6.0 * d_r)
    tau_g = torch.as_tensor(tau_g, dtype=dtype, device=pe.device).expand_as(d_r)
    lam = 1.0 / (d_r * tau_g)
    mean = _langevin_torch(lam)
    asymptote = u0**2 * tau_g / (2.0 * lam**2) * (1.0 + 1.0 / lam)
    large = lam > _LARGE_LAMBDA
    # the Legendre sum where it holds; elsewhere at lambda = 1 (finite, cheap), then discarded
    lam_l = torch.where(large, torch.ones_like(lam), lam)
    d_l = 1.0 / (lam_l * tau_g)
    mean_l = _langevin_torch(lam_l)
    n_modes = int(2 * float(lam_l.detach().max())) + _EXTRA_MODES
    n = torch.arange(1, n_modes + 1, dtype=dtype, device=pe.device)
    couple = n * (n + 1) / (2 * n + 1)
    eye = torch.eye(n_modes, dtype=dtype, device=pe.device)
    band = torch.diag(couple[:-1], -1) - torch.diag(couple[1:], 1)  # the torque's part, times tau_G
    matrix = d_l[:, None, None] * (eye * (n * (n + 1))) + band / tau_g[:, None, None]
    rhs = torch.zeros(len(lam), n_modes, 1, dtype=dtype, device=pe.device)
    rhs[:, 0] = 1.0
    a = torch.linalg.solve(matrix, rhs)[..., 0]
    nodes, weights = (torch.as_tensor(v, dtype=dtype, device=pe.device)
                      for v in np.polynomial.legendre.leggauss(n_modes + 2))
    density = torch.exp(lam_l[:, None] * (nodes - 1.0))
    density = density / (weights * density).sum(-1, keepdim=True)
    values = torch.as_tensor(np.polynomial.legendre.legvander(nodes.cpu().numpy(), n_modes)[:, 1:], dtype=dtype,
                             device=pe.device)
    moments = (weights * density * (nodes - mean_l[:, None])) @ values
    legendre = u0**2 * (moments * a).sum(-1)
    return mean, torch.where(large, asymptote, legendre)
