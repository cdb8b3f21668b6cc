"""Constants and closed forms shared by the estimators of :mod:`inertia_cli.noise.fit`."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import UsageError
from ..model import TERM_NAMES, GaussMarkov, avar_basis

__all__ = [
    "FIT_TERMS",
    "TERM_ALPHA",
    "Z95_ONE",
    "EdfFunc",
    "GAUSS_MARKOV_COUNTS",
    "avar_basis",
    "gauss_markov_avar",
    "design_matrix",
    "check_gauss_markov",
    "default_edf",
    "slope_alpha",
]

#: Term names in model order.
FIT_TERMS: tuple[str, ...] = TERM_NAMES

#: Power-law exponent alpha (S_y ~ f^alpha) used for the EDF of a point that a term dominates.
#: R (rate ramp, S ~ f^-3) has no convergent overlapping-AVAR EDF; alpha = -2 (random walk) is
#: the closest admissible value and gives the fewest degrees of freedom of all, i.e. it is the
#: conservative choice.
TERM_ALPHA: dict[str, int] = {"Q": 2, "N": 0, "B": -1, "K": -2, "R": -2}

#: one-sided 95 % normal quantile
Z95_ONE = 1.6448536269514722

#: Equivalent degrees of freedom of an overlapping AVAR point: f(alpha, m, n_samples).
EdfFunc = Callable[[int, int, int], float]

#: Allowed numbers of Gauss-Markov terms (``gauss_markov`` / ``--gauss-markov``).
GAUSS_MARKOV_COUNTS: tuple[int, ...] = (0, 1, 2)


def gauss_markov_avar(tau_s: NDArray[np.float64], sigma: float, tau_c_s: float) -> NDArray[np.float64]:
    """AVAR of a first-order Gauss-Markov rate process of stationary sd ``sigma`` [unit^2].

    The exact closed form of :meth:`inertia_cli.noise.model.GaussMarkov.avar`; limits
    K^2 tau/3 with K^2 = 2 sigma^2/T for tau << T and N^2/tau with N^2 = 2 sigma^2 T for
    tau >> T; peak 0.617 sigma (deviation) at tau = 1.893 T.
    """
    return GaussMarkov(float(sigma), float(tau_c_s), status="fitted").avar(tau_s)


def design_matrix(tau: NDArray[np.float64], terms: Sequence[str], tau_c: Sequence[float]) -> NDArray[np.float64]:
    """(k, p) AVAR columns at ``tau``: the IEEE ``terms`` (unit coefficients), then one unit-sigma
    Gauss-Markov column per correlation time in ``tau_c``."""
    cols = [avar_basis(tau, terms)]
    for tc in tau_c:
        cols.append(gauss_markov_avar(tau, 1.0, tc)[:, None])
    return np.hstack(cols)


def check_gauss_markov(gauss_markov: Any) -> int:
    """``gauss_markov`` as an int in :data:`GAUSS_MARKOV_COUNTS`, else UsageError (exit 2)."""
    if isinstance(gauss_markov, bool) or gauss_markov not in GAUSS_MARKOV_COUNTS:
        raise UsageError(
            f"--gauss-markov / gauss_markov: {gauss_markov!r} is not allowed; expected one of "
            f"{', '.join(str(k) for k in GAUSS_MARKOV_COUNTS)}"
        )
    return int(gauss_markov)


def default_edf() -> EdfFunc:
    """Greenhall's EDF of the overlapping AVAR (:func:`inertia_cli.noise.edf.equivalent_dof`)."""
    from ..edf import equivalent_dof

    return equivalent_dof  # type: ignore[return-value]


def slope_alpha(tau: NDArray[np.float64], avar: NDArray[np.float64]) -> NDArray[np.int64]:
    """Noise exponent alpha at each tau from the measured curve: alpha = -2 mu - 1 with mu the
    local log-log slope of the ADEV (central differences over the neighbours, one-sided at the
    ends), rounded and clipped to [-2, 2]. mu = -1 cannot tell alpha = +1 from +2: +2 is taken.
    """
    if tau.size < 2:
        return np.zeros(tau.size, dtype=np.int64)
    mu = np.gradient(0.5 * np.log(avar), np.log(tau))
    return np.clip(np.rint(-2.0 * mu - 1.0), -2, 2).astype(np.int64)
