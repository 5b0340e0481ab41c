"""Kernel estimate of the Hilbert-Schmidt conditional independence criterion (HSCIC), for PALR.

HSCIC(X, Y | Z) (Park & Muandet, NeurIPS 2020) is zero when X and Y are independent given Z. With
Gaussian kernel matrices Kx, Ky, Kz on a batch of n samples and the kernel-ridge weights
W = (Kz + n * ridge * I)^-1, row i of A = Kz W gives the conditional mean embedding at z_i, and

    HSCIC^2(z_i) = a_i' (Kx * Ky) a_i - 2 a_i' ((Kx a_i) * (Ky a_i)) + (a_i' Kx a_i)(a_i' Ky a_i),

averaged over i. Shapes: x (n, dx), y (n, dy), z (n, dz) -> scalar.
"""

from __future__ import annotations

import torch
from torch import Tensor


def gaussian_kernel(x: Tensor) -> Tensor:
    """exp(-|xi - xj|^2 / (2 s^2)) with the median heuristic for s (bandwidth not differentiated)."""
    sq = torch.cdist(x, x).pow(2)
    positive = sq.detach()[sq.detach() > 0]
    bandwidth = positive.median() if positive.numel() else torch.tensor(1.0, device=x.device)
    return torch.exp(-sq / (2 * bandwidth))


def hscic(x: Tensor, y: Tensor, z: Tensor, ridge: float = 1e-2) -> Tensor:
    n = x.shape[0]
    kx, ky, kz = gaussian_kernel(x), gaussian_kernel(y), gaussian_kernel(z)
    eye = torch.eye(n, device=x.device, dtype=x.dtype)
    a = torch.linalg.solve(kz + n * ridge * eye, kz).T  # = Kz W (both symmetric)
    a_kx, a_ky = a @ kx, a @ ky
    term1 = ((a @ (kx * ky)) * a).sum(1)
    term2 = (a * a_kx * a_ky).sum(1)
    term3 = (a_kx * a).sum(1) * (a_ky * a).sum(1)
    return (term1 - 2 * term2 + term3).mean()
