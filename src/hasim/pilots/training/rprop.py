"""Full-batch Rprop training of an :class:`~hasim.pilots.mlp.MLP` (DESIGN 6, "NFQ").

Two variants of Igel & Huesken (2000), "Improving the Rprop learning algorithm":

* ``"irprop+"`` (the **default**, recommended): per-weight step sizes grow by
  ``eta+`` while the gradient keeps its sign and shrink by ``eta-`` when it flips;
  on a flip the previous weight step is undone ("weight backtracking") *only if
  the error increased* since the last epoch, and the stored gradient is zeroed.
* ``"irprop-"``: the same without backtracking: on a flip the step size shrinks,
  the stored gradient is zeroed and that weight does not move this epoch (this is
  what ``torch.optim.Rprop`` implements).

Constants (Riedmiller & Braun 1993 defaults): ``eta+ = 1.2``, ``eta- = 0.5``,
initial step ``delta0 = 0.1``, steps kept in ``[1e-6, 50]``. Only gradient signs
matter, so the scale of the loss is irrelevant. Every call to :func:`train` starts
from a fresh optimiser state (NFQ rebuilds its targets each iteration, so old
step sizes would refer to another problem); the network itself is warm-started.

Stopping (shared notes, section 5): after at most ``epochs`` updates, or earlier
when the relative improvement of the best MSE so far over the last ``window`` = 20
epochs, ``(B[k-20] - B[k]) / B[k-20]`` with ``B[k] = min(E[0..k])``, falls below
``tol`` = 1e-4. Two refinements, both ours: the test applies only from ``window``
epochs after the MSE first dropped below its starting value, and the parameters
with the lowest MSE seen are restored at the end (``keep_best``). The first
Rprop steps of a warm-started network move every weight by ``delta0`` and can
raise the error for dozens of epochs; a plain test could stop inside that
transient and return a worse network than it started from, or (with
``keep_best``) the same one, after which a deterministic NFQ would see the same
targets again and stall.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from hasim.pilots.mlp import MLP
from hasim.types import FloatArray

__all__ = ["RpropConfig", "Variant", "train"]

Variant = Literal["irprop+", "irprop-"]


@dataclass(frozen=True, slots=True)
class RpropConfig:
    """Rprop hyper-parameters (Igel & Huesken 2000; Riedmiller & Braun 1993 defaults).

    Attributes:
        variant: ``"irprop+"`` (default: backtracking when the error grew) or ``"irprop-"``.
        eta_plus: step-size growth factor while the gradient sign is kept.
        eta_minus: step-size shrink factor on a sign change.
        delta0: initial step size (parameter units).
        delta_min: smallest step size.
        delta_max: largest step size.
        window: epochs over which the relative improvement is measured for early stopping.
        keep_best: restore the parameters of the lowest MSE seen when training ends.
    """

    variant: Variant = "irprop+"
    eta_plus: float = 1.2
    eta_minus: float = 0.5
    delta0: float = 0.1
    delta_min: float = 1e-6
    delta_max: float = 50.0
    window: int = 20
    keep_best: bool = True

    def __post_init__(self) -> None:
        if self.variant not in ("irprop+", "irprop-"):
            raise ValueError(f"rprop: unknown variant {self.variant!r}")
        if not (0.0 < self.eta_minus < 1.0 < self.eta_plus):
            raise ValueError("rprop: need 0 < eta_minus < 1 < eta_plus")
        if not (0.0 < self.delta_min <= self.delta0 <= self.delta_max):
            raise ValueError("rprop: need 0 < delta_min <= delta0 <= delta_max")
        if self.window < 1:
            raise ValueError("rprop: window must be >= 1")


def _converged(best: list[float], first_gain: int | None, window: int, tol: float | None) -> bool:
    """Early stop on the running-best MSE ``best`` (one entry per epoch so far).

    ``first_gain`` is the first epoch whose MSE was below the starting one (None: none yet).
    """
    if best[-1] == 0.0:
        return True
    k = len(best) - 1
    if tol is None or first_gain is None or k - window < first_gain:
        return False
    old, new = best[k - window], best[k]
    return bool((old - new) <= tol * old)


def train(
    mlp: MLP,
    x: FloatArray,
    target: FloatArray,
    epochs: int = 300,
    tol: float | None = 1e-4,
    *,
    config: RpropConfig | None = None,
    sample_weight: FloatArray | None = None,
) -> FloatArray:
    """Train ``mlp`` in place by full-batch Rprop on the mean squared error.

    Args:
        mlp: the network (its :attr:`~hasim.pilots.mlp.MLP.params` are updated in place).
        x: (B, n_in) inputs (already scaled).
        target: (B,) or (B, n_out) targets (already scaled).
        epochs: largest number of weight updates.
        tol: early-stopping threshold on the relative MSE improvement over
            ``config.window`` epochs; None disables early stopping.
        config: hyper-parameters and variant (default :class:`RpropConfig`, iRprop+).
        sample_weight: optional (B,) pattern weights (e.g. hint-to-goal patterns).

    Returns:
        The MSE history: entry ``k`` is the error after ``k`` updates (entry 0 is the
        starting error), so its length is the number of updates plus one. With
        ``keep_best`` the network ends with the parameters of ``history.min()``.
    """
    cfg = RpropConfig() if config is None else config
    p = mlp.params
    delta = np.full_like(p, cfg.delta0)
    g_prev = np.zeros_like(p)
    dw_prev = np.zeros_like(p)
    err, g = mlp.loss_and_grad(x, target, sample_weight)
    hist, best = [err], [err]
    best_p = p.copy()
    err_prev = np.inf
    first_gain: int | None = None
    for _ in range(epochs):
        if _converged(best, first_gain, cfg.window, tol):
            break
        prod = g_prev * g
        grow = prod > 0.0
        flip = prod < 0.0
        delta = np.where(grow, np.minimum(delta * cfg.eta_plus, cfg.delta_max), delta)
        delta = np.where(flip, np.maximum(delta * cfg.eta_minus, cfg.delta_min), delta)
        dw = -np.sign(g) * delta
        if cfg.variant == "irprop+" and err > err_prev:
            dw = np.where(flip, -dw_prev, dw)  # undo the previous step of flipped weights
        else:
            dw = np.where(flip, 0.0, dw)
        g = np.where(flip, 0.0, g)
        p += dw
        g_prev, dw_prev, err_prev = g, dw, err
        err, g = mlp.loss_and_grad(x, target, sample_weight)
        hist.append(err)
        if err < best[-1]:
            best_p[:] = p
        if first_gain is None and err < hist[0]:
            first_gain = len(hist) - 1
        best.append(min(err, best[-1]))
    if cfg.keep_best and best[-1] < err:
        p[:] = best_p
    return np.asarray(hist, dtype=np.float64)
