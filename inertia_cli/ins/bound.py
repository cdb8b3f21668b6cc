"""The alignment bound: the smallest attitude error std any aligner on the torqued platform can
reach with the scenario's noise model (``docs/alignment.md``, "Bound").

For a linear Gaussian model the posterior Cramer-Rao bound is the Kalman covariance of the
augmented model (Tichavsky, Muravchik & Nehorai, IEEE TSP 46(5), 1998), so the bound needs no
data: :func:`covariance_recursion` runs the covariance of the optimal filter of
:class:`~inertia_cli.ins.error_model.LinearErrorModel` over the run, one accelerometer sample
per step (the rows are updated one after the other, Joseph-equivalent for scalar updates,
symmetrised). ``std(t_k)`` is the std of the attitude at t_k given the readings before t_k
(what a platform can have at t_k). The gains are kept: the Kalman aligner uses them.

Error budget: with the gains fixed, the attitude error is linear in the independent noise
sources, so its variance at t_max is the sum of one term per source; a backward pass
(adjoint) accumulates each source's share exactly (:func:`error_budget`). The shares add up
to the bound's variance (tested).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtri  # = scipy.stats.norm.ppf, without importing scipy.stats (~0.8 s)

from ..units import DPH_TO_RAD_S, RAD_TO_DEG
from .error_model import ErrorSource, LinearErrorModel

__all__ = ["CovarianceRun", "covariance_recursion", "covariance_recursion_numpy", "error_budget", "error_budget_numpy", "AlignmentBound", "confidence_k",
           "CHANNELS", "BOUND_CURVE_POINTS", "scenario_bound", "INFORMATION_SETS", "ALIGNER_INFORMATION",
           "share_text", "dominant_dict", "UNSEEN_WORDS"]

Array = NDArray[np.float64]
#: Channel names in state order (delta_E = pitch, delta_N = roll, delta_U = heading).
CHANNELS: tuple[str, str, str] = ("pitch", "roll", "heading")
_JSON_ORDER = ("roll", "pitch", "heading")
#: Points of the bound curve in the JSON (geometric in time, plus t = 0 and t_max).
BOUND_CURVE_POINTS = 120
#: z of the "median" time: P(|e| <= tol) = 1/2 when 0.6745 sigma = tol (Gaussian error).
_Z_MEDIAN = float(ndtri(0.75))


#: A noise source is named in a reason when it holds at least this share of the variance ...
CONTRIBUTOR_SHARE = 0.05
#: ... and at most this many are named.
CONTRIBUTORS_MAX = 3
#: The bound is numerically zero when the error model's numerical floor holds this share.
DEGENERATE_SHARE = 0.5
#: Said after a term the record could not see (used at its 95 % upper bound).
UNSEEN_WORDS = " (unseen: at its joint 95 % upper bound)"


def share_text(share: float) -> str:
    """A share of variance in words: "74 %", "2.6 %", "0.03 %" (never a bare "0 %")."""
    p = 100.0 * share
    if p >= 9.5:
        return f"{p:.0f} %"
    if p >= 0.01:
        return f"{p:.2g} %"
    return "< 0.01 %"


def dominant_dict(src: ErrorSource, share: float, origin: str = "bound budget") -> dict[str, Any]:
    """JSON of a dominant term: ``{"source", "description", "name", "share", "status", "from"}``."""
    return {"source": src.label, "description": src.description, "name": src.name, "share": share,
            "status": src.status, "from": origin}


def confidence_k(confidence: float) -> float:
    """Two-sided Gaussian multiplier: P(|e| <= k sigma) = confidence (1.96 for 0.95)."""
    return float(ndtri(0.5 * (1.0 + confidence)))


@dataclass(frozen=True)
class CovarianceRun:
    """Output of :func:`covariance_recursion`.

    Attributes
    ----------
    std_rad : (n+1, 3) [rad]  attitude std at t_k = k dt given the readings before t_k
    gains : (n, M, n_states)  scalar gains of the row-by-row update at each step (M rows)
    p_final : (n_states, n_states)  covariance at t_n (scaled states)
    """

    std_rad: Array
    gains: Array
    p_final: Array


def _csr(mat: Array) -> tuple[NDArray[np.int64], NDArray[np.int64], Array]:
    """Row starts, columns and values of the non-zeros of a dense matrix (CSR, row by row)."""
    rows, cols = np.nonzero(mat)
    ptr = np.zeros(mat.shape[0] + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=mat.shape[0]), out=ptr[1:])
    return ptr, cols.astype(np.int64), np.ascontiguousarray(mat[rows, cols], dtype=np.float64)


def _use_kernels() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:  # pragma: no cover - numba is a dependency; the numpy loops are the fallback
        return False
    return True


def covariance_recursion(model: LinearErrorModel, n_steps: int) -> CovarianceRun:
    """Covariance of the optimal filter over ``n_steps`` steps (readings at steps 0..n-1).

    Compiled (:func:`inertia_cli.ins.bound_kernels.covariance_loop`, sparse ``phi``); equal
    to :func:`covariance_recursion_numpy` to rounding (tested).
    """
    if not _use_kernels():  # pragma: no cover
        return covariance_recursion_numpy(model, n_steps)
    from .bound_kernels import covariance_loop

    ns = model.n_states
    p = np.ascontiguousarray(model.p0.sum(axis=0), dtype=np.float64)
    std = np.empty((n_steps + 1, 3))
    gains = np.empty((n_steps, model.h.shape[0], ns))
    covariance_loop(*_csr(model.phi), *_csr(model.h), np.ascontiguousarray(model.qd.sum(axis=0)),
                    np.ascontiguousarray(model.r.sum(axis=0), dtype=np.float64), p, std, gains)
    return CovarianceRun(std_rad=std, gains=gains, p_final=p)


def covariance_recursion_numpy(model: LinearErrorModel, n_steps: int) -> CovarianceRun:
    """The numpy loop of :func:`covariance_recursion` (the oracle of the compiled kernel, tests)."""
    phi, h = model.phi, model.h
    qd = model.qd.sum(axis=0)
    r = model.r.sum(axis=0)
    p = model.p0.sum(axis=0).copy()
    ns = model.n_states
    rows = h.shape[0]
    std = np.empty((n_steps + 1, 3))
    gains = np.empty((n_steps, rows, ns))
    idx = [np.flatnonzero(h[row]) for row in range(rows)]
    hv = [h[row, idx[row]] for row in range(rows)]
    phi_t = phi.T.copy()
    std[0] = np.sqrt(np.diag(p)[:3])
    for k in range(n_steps):
        for row in range(rows):
            ph = p[:, idx[row]] @ hv[row]
            s = float(ph[idx[row]] @ hv[row]) + r[row]
            kk = ph / s
            gains[k, row] = kk
            p -= np.outer(kk, ph)
        p = phi @ p @ phi_t + qd
        p = 0.5 * (p + p.T)
        std[k + 1] = np.sqrt(np.maximum(np.diag(p)[:3], 0.0))
    return CovarianceRun(std_rad=std, gains=gains, p_final=p)


def error_budget(model: LinearErrorModel, run: CovarianceRun) -> Array:
    """Variance of the attitude error at t_n [rad^2] contributed by each source, shape (S, 3).

    Backward (adjoint) pass: ``L`` maps the state error at the current step to the final
    attitude error; each source's process noise, measurement noise and initial covariance add
    ``diag(L Q L^T)``. The process-noise sums are accumulated as ``sum_k L_k^T L_k`` per channel
    and contracted with every source's constant Q_d once at the end. Compiled
    (:func:`inertia_cli.ins.bound_kernels.budget_loop`); equal to :func:`error_budget_numpy` to
    rounding (tested).
    """
    if not _use_kernels():  # pragma: no cover
        return error_budget_numpy(model, run)
    from .bound_kernels import budget_loop

    ns = model.n_states
    lmat = np.zeros((3, ns))
    lmat[:, :3] = np.eye(3)
    acc = np.zeros((3, ns, ns))
    c_r = np.zeros((model.h.shape[0], 3))
    budget_loop(*_csr(model.phi), *_csr(model.h), np.ascontiguousarray(run.gains), lmat, acc, c_r)
    var_q = np.einsum("anm,snm->sa", acc, model.qd)
    var_r = model.r @ c_r  # (S, M) @ (M, 3)
    var_p0 = np.einsum("an,snm,am->sa", lmat, model.p0, lmat)
    return var_q + var_r + var_p0


def error_budget_numpy(model: LinearErrorModel, run: CovarianceRun) -> Array:
    """The numpy loop of :func:`error_budget` (the oracle of the compiled kernel, tests)."""
    phi, h = model.phi, model.h
    ns = model.n_states
    n_steps = run.gains.shape[0]
    lmat = np.zeros((3, ns))
    lmat[:, :3] = np.eye(3)
    acc = np.zeros((3, ns, ns))  # sum over steps of outer(L[a], L[a])
    rows = h.shape[0]
    c_r = np.zeros((rows, 3))  # sum of squared measurement-noise gains (row, channel)
    for k in range(n_steps - 1, -1, -1):
        acc += lmat[:, :, None] * lmat[:, None, :]  # noise w_k driving step k -> k+1
        lmat = lmat @ phi
        for row in range(rows - 1, -1, -1):  # undo the row updates in reverse order
            a = lmat @ run.gains[k, row]
            c_r[row] += a * a
            lmat = lmat - np.outer(a, h[row])
    var_q = np.einsum("anm,snm->sa", acc, model.qd)
    var_r = model.r @ c_r  # (S, M) @ (M, 3)
    var_p0 = np.einsum("an,snm,am->sa", lmat, model.p0, lmat)
    return var_q + var_r + var_p0


def _time_below(time_s: Array, std: Array, level: float) -> float | None:
    """First time after which ``std`` stays <= level (None if it is above at the end)."""
    above = std > level
    if not above.any():
        return float(time_s[0])
    last = int(np.flatnonzero(above)[-1])
    return None if last == len(std) - 1 else float(time_s[last + 1])


@dataclass(frozen=True)
class AlignmentBound:
    """The bound of one scenario: std curves, the t_max budget, screens and verdicts.

    Attributes
    ----------
    time_s : (n+1,) [s]
    std_rad : (n+1, 3) [rad]  channels in :data:`CHANNELS` order
    budget_source : (S, 3) array or callable  variance at t_max per source (:attr:`budget_var_rad2`)
    sources : tuple of ErrorSource
    tolerance_rad, confidence : the tube half-width and the required fraction of runs inside it
    lat_rad, omega_n_rad_s : float
    screens : dict  heading screens of the research note (section 5)
    model_info : dict  states, flicker bands, information set
    """

    time_s: Array
    std_rad: Array
    budget_source: Any  # (S, 3) array, or a callable giving it (computed on first use)
    sources: tuple[ErrorSource, ...]
    tolerance_rad: float
    confidence: float
    omega_n_rad_s: float
    screens: dict[str, Any]
    model_info: dict[str, Any]
    information: str = "torqued"

    @property
    def k(self) -> float:
        return confidence_k(self.confidence)

    @property
    def budget_var_rad2(self) -> Array:
        """(S, 3) variance at t_max per source [rad^2]: the backward pass runs on first use, so a
        bound that is only compared with the tube (the unseen terms at zero) never pays for it."""
        b = self.budget_source
        if callable(b):
            b = b()
            object.__setattr__(self, "budget_source", b)
        return b  # type: ignore[no-any-return]

    @property
    def final_std_rad(self) -> Array:
        return self.std_rad[-1]

    def achievable(self) -> NDArray[np.bool_]:
        """Per channel: an optimal aligner is inside the tube with the required confidence at t_max."""
        return self.k * self.final_std_rad <= self.tolerance_rad

    def time_s_at(self, channel: int, z: float) -> float | None:
        """First time after which ``z * std`` stays inside the tube (None: not by t_max)."""
        return _time_below(self.time_s, self.std_rad[:, channel], self.tolerance_rad / z)

    @property
    def label(self) -> str:
        """Row label of the verdict tables: ``"bound (torqued)"`` or ``"bound (geo-held)"``."""
        return f"bound ({self.information})"

    def shares(self, channel: int) -> list[tuple[ErrorSource, float]]:
        """Every source with its share of the variance at t_max, largest first."""
        var = np.maximum(self.budget_var_rad2[:, channel], 0.0)
        total = float(var.sum())
        out = [(src, float(v) / total if total > 0 else 0.0) for src, v in zip(self.sources, var)]
        return sorted(out, key=lambda e: -e[1])

    def degenerate(self, channel: int) -> bool:
        """The bound is numerically zero: the error model's numerical white floor (added to keep
        the covariance regular, :data:`~inertia_cli.ins.error_model.NUMERICAL_FLOOR`) holds at
        least :data:`DEGENERATE_SHARE` of its variance, i.e. the scenario has (almost) no sensor
        noise in this channel. No ratio to it is meaningful."""
        return any(src.term == "floor" and share >= DEGENERATE_SHARE for src, share in self.shares(channel))

    def prior_share(self, channel: int) -> float:
        return sum(share for src, share in self.shares(channel) if src.term == "prior")

    def unseen_share(self, channel: int) -> float:
        """Share of the variance at t_max from terms the record could not see (used at their 95 %
        upper bounds, ``status = "upper-bound"``)."""
        return sum(share for src, share in self.shares(channel) if src.unseen)

    def contributors(self, channel: int) -> list[tuple[ErrorSource, float]]:
        """The noise sources named by the reason: those holding at least
        :data:`CONTRIBUTOR_SHARE` of the variance (at most :data:`CONTRIBUTORS_MAX`), or else the
        largest one; the prior (initial error) and the numerical floor are not noise sources."""
        noise = [(s, v) for s, v in self.shares(channel) if s.term not in ("prior", "floor") and v > 0]
        big = [(s, v) for s, v in noise if v >= CONTRIBUTOR_SHARE][:CONTRIBUTORS_MAX]
        return big or noise[:1]

    def dominant(self, channel: int) -> tuple[ErrorSource | None, float, float]:
        """The largest share of the variance at t_max, its share and the prior's share.

        The prior (initial error) is a candidate: when the estimate barely improves on its
        initial error, that, not a noise term with a share of 0 %, is what dominates. None
        when the bound is numerically zero (:meth:`degenerate`)."""
        prior = self.prior_share(channel)
        if self.degenerate(channel):
            return None, 0.0, prior
        best = next(((s, v) for s, v in self.shares(channel) if s.term != "floor" and v > 0), None)
        if best is None:
            return None, 0.0, prior
        return best[0], best[1], prior

    def _budget_words(self, channel: int) -> str:
        """"east gyro rate random walk 0.0104 deg/h/sqrt(h) 45 %, ...; initial error (prior 4 deg) 0.1 %"."""
        parts = [f"{src.description}{UNSEEN_WORDS if src.unseen else ''} {share_text(v)}"
                 for src, v in self.contributors(channel)]
        text = ", ".join(parts) if parts else "no sensor noise"
        prior = self.prior_share(channel)
        if prior >= 1e-4:
            p0 = self.model_info.get("prior_deg")
            p0_txt = f" (prior {float(p0[channel]):.3g} deg)" if p0 else ""
            text += f"; initial error{p0_txt} {share_text(prior)}"
        return text

    def north_sentence(self) -> str | None:
        """The north-finding screen in words, when it fails (heading only)."""
        if not self.screens.get("no_north_finding"):
            return None
        om = self.omega_n_rad_s
        drift = [s for s in self.sources if s.channel == "gyro_x" and s.term in ("B", "bias", "GM") and s.value_si >= om]
        what = (max(drift, key=lambda s: s.value_si).description if drift
                else "the east gyro's drift")
        return (f"North cannot be found with this gyro: {what} is not below the horizontal Earth rate "
                f"{om / DPH_TO_RAD_S:.3g} deg/h, so Earth rate cannot be told apart from the gyro's drift (the "
                "small-angle bound is then only indicative)")

    def _limits(self, channel: int) -> list[str]:
        """The sentences after the budget of a failing channel: prior-limited, north-finding."""
        out = []
        name = CHANNELS[channel]
        if self.prior_share(channel) > 0.5:
            out.append(f"The {name} estimate barely improves on its initial error")
        if name == "heading":
            north = self.north_sentence()
            if north:
                out.append(north)
        return out

    def reason(self, channel: int) -> str:
        """Plain-words verdict of the bound for one channel: where an optimal aligner ends
        against the tube; the real contributors of its variance with their shares (terms the
        record could not see marked), the prior separately; the north-finding screen as a
        sentence of its own."""
        name = CHANNELS[channel]
        tol = self.tolerance_rad * RAD_TO_DEG
        s = float(self.final_std_rad[channel]) * RAD_TO_DEG
        ks = self.k * s
        pct = f"{100 * self.confidence:.0f} %"
        t_end = float(self.time_s[-1])
        if self.degenerate(channel):
            return (f"the bound is numerically zero ({s:.2g} deg): the scenario has no sensor noise in this channel "
                    "(only the error model's numerical floor), so no ratio to it is given")
        budget = f"; its {name} variance at {t_end:g} s: {self._budget_words(channel)}"
        if self.achievable()[channel]:
            t = self.time_s_at(channel, self.k)
            return (f"an optimal aligner is inside the +/-{tol:g} deg tube with {pct} of runs"
                    + (f" from {t:.0f} s" if t is not None else "") + f" ({ks:.3g} deg at {pct} at {t_end:g} s)"
                    + budget)
        far = "far outside" if ks >= 3 * tol else "outside"
        head = f"an optimal aligner ends at ~{s:.3g} deg ({ks:.3g} deg at {pct}), {far} the +/-{tol:g} deg tube"
        return ". ".join([head + budget] + self._limits(channel))

    def limit_reason(self, channel: int) -> str:
        """Why an aligner of this information set cannot align a channel the bound fails: the
        same facts as :meth:`reason`, worded for the aligner's row."""
        tol = self.tolerance_rad * RAD_TO_DEG
        ks = self.k * float(self.final_std_rad[channel]) * RAD_TO_DEG
        pct = f"{100 * self.confidence:.0f} %"
        far = "far outside" if ks >= 3 * tol else "outside"
        head = (f"The sensor is the limit: an optimal aligner on the same hardware ({self.information} bound) ends at "
                f"{ks:.3g} deg at {pct}, {far} the tube too; its variance: {self._budget_words(channel)}")
        return ". ".join([head] + self._limits(channel))

    def to_dict(self) -> dict[str, Any]:
        t = self.time_s
        n = len(t)
        idx = np.unique(np.concatenate([[0, n - 1], np.round(np.geomspace(1, n - 1, BOUND_CURVE_POINTS)).astype(int)]))
        curve: dict[str, Any] = {"t_s": [float(x) for x in t[idx]]}
        chans: dict[str, Any] = {}
        ok = self.achievable()
        for name in _JSON_ORDER:
            i = CHANNELS.index(name)
            curve[name] = [float(x) * RAD_TO_DEG for x in self.std_rad[idx, i]]
            var = self.budget_var_rad2[:, i]
            total = float(var.sum())
            budget = sorted(({"source": s.label, "name": s.name, "description": s.description, "status": s.status,
                              "std_deg": math.sqrt(max(float(v), 0.0)) * RAD_TO_DEG,
                              "share": float(v) / total if total > 0 else None}
                             for s, v in zip(self.sources, var)), key=lambda e: -(e["share"] or 0.0))
            src, share, _ = self.dominant(i)
            unseen = [{"source": s.label, "name": s.name, "description": s.description, "share": v}
                      for s, v in self.shares(i) if s.unseen]
            chans[name] = {
                "std_deg": float(self.final_std_rad[i]) * RAD_TO_DEG,
                "k_std_deg": self.k * float(self.final_std_rad[i]) * RAD_TO_DEG,
                "achievable": bool(ok[i]),
                "verdict": "achievable" if ok[i] else "not achievable",
                "limited_by": None if ok[i] else "sensor",
                "reason": self.reason(i),
                "degenerate": self.degenerate(i),
                "prior_share": self.prior_share(i),
                "unseen_share": sum(e["share"] for e in unseen),
                "unseen_terms": unseen,
                "time_median_s": self.time_s_at(i, _Z_MEDIAN),
                "time_p95_s": self.time_s_at(i, confidence_k(0.95)),
                "time_s": self.time_s_at(i, self.k),
                "time_1sigma_s": self.time_s_at(i, 1.0),
                "dominant_term": None if src is None else dominant_dict(src, share),
                "budget": budget,
            }
        return {
            "method": ("covariance of the optimal (Kalman) filter of the linear stationary-platform error model "
                       "with one shaping filter per noise term (flicker as Gauss-Markov poles); the posterior "
                       "Cramer-Rao bound of the " + ("torqued platform (accelerometers read, gyros torqued)"
                                                    if self.information == "torqued" else
                                                    "geo-held platform (accelerometers and gyros read)")),
            "information": self.information,
            "label": self.label,
            "information_set": INFORMATION_SETS[self.information],
            "confidence": self.confidence,
            "k": self.k,
            "tolerance_deg": self.tolerance_rad * RAD_TO_DEG,
            "channels": chans,
            "curve": curve,
            "screens": self.screens,
            "model": self.model_info,
        }


# ----------------------------------------------------------------------------------------
def _screens(sc: Any, gyro: list[Any], accel: list[Any], gb: Array, ab: Array) -> dict[str, Any]:
    """Heading screens of the research note, section 5 (east gyro, east/north accelerometers)."""
    site = sc.site
    om_n, g = site.omega_n, site.g
    gx, ay = gyro[0], accel[1]
    n_g = gx.value("N") if gx is not None else 0.0
    b_g = gx.value("B") if gx is not None else 0.0
    gm = math.sqrt(sum(m.effective_sigma**2 for m in gx.gauss_markov)) if gx is not None else 0.0
    n_a = ay.value("N") if ay is not None else 0.0
    floor = math.hypot(float(gb[0]), float(ab[0]) * site.omega_u / g) / om_n
    return {
        "white_limit_deg": (n_g / (om_n * math.sqrt(sc.t_max_s))) * RAD_TO_DEG,
        "white_limit_formula": "N / (Omega cos L sqrt(t_max)), N the east gyro's angle random walk (white noise only)",
        "bias_instability_deg": b_g / om_n * RAD_TO_DEG,
        "unobservable_floor_deg": floor * RAD_TO_DEG,
        "leveling_time_constant_s": (n_a / (g * n_g)) if n_g > 0 else None,
        "horizontal_earth_rate_rad_s": om_n,
        "no_north_finding": bool(max(b_g, gm, float(gb[0])) >= om_n),
    }


def _key(sc: Any, gyro: list[Any], accel: list[Any], gb: Array, ab: Array) -> tuple[Any, ...]:
    return (sc.lat_rad, sc.g_m_s2, sc.dt_s, sc.n_steps, tuple(repr(c) for c in gyro + accel),
            tuple(gb.tolist()), tuple(ab.tolist()), sc.prior_rad, sc.kalman.poles_per_decade)


_CACHE: dict[tuple[Any, ...], list[Any]] = {}  # key -> [model, covariance run, budget or None]
_CACHE_SIZE = 6
#: What each information set reads (the bound of an aligner is the one of its hardware).
INFORMATION_SETS: dict[str, str] = {
    "torqued": "torqued platform (stabilised on its gyros), horizontal accelerometers read: two-stage, kalman",
    "geo-held": "platform held fixed to the base, accelerometers and gyros read: optimization",
}
#: The information set of each aligner.
ALIGNER_INFORMATION: dict[str, str] = {"two-stage": "torqued", "kalman": "torqued", "optimization": "geo-held"}


def _bound_key(sc: Any, information: str) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
    from .error_model import scenario_channels

    channels = scenario_channels(sc)
    return _key(sc, *channels[:4]) + (information,), channels


def _bound_entry(sc: Any, information: str, channels: tuple[Any, ...]) -> list[Any]:
    from .error_model import build_error_model

    gyro, accel, gb, ab, _ = channels
    model = build_error_model(sc.site, dt_s=sc.dt_s, n_steps=sc.n_steps, gyro=gyro, accel=accel,
                              gyro_bias_sigma_rad_s=gb, accel_bias_sigma_m_s2=ab, prior_rad=sc.prior_rad,
                              poles_per_decade=sc.kalman.poles_per_decade, information=information)
    return [model, covariance_recursion(model, sc.n_steps), None]


def _remember(key: tuple[Any, ...], entry: list[Any]) -> list[Any]:
    if len(_CACHE) >= _CACHE_SIZE:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = entry
    return entry


#: Bound entries being computed elsewhere (``predict``'s helper process): calls returning
#: ``[(key, [model, covariance run, budget]), ...]``, drained on the first cache miss.
_PENDING: list[Any] = []


def bound_entries(requests: list[tuple[Any, str]]) -> list[tuple[tuple[Any, ...], list[Any]]]:
    """The cache entries (error model, covariance recursion, error budget) of the
    ``(scenario, information)`` requests, for :func:`prefetch` (computed in ``predict``'s helper
    process: the same code, so the same arrays bit for bit)."""
    out = []
    for sc, information in requests:
        key, channels = _bound_key(sc, information)
        entry = _bound_entry(sc, information, channels)
        entry[2] = error_budget(entry[0], entry[1])
        out.append((key, entry))
    return out


def prefetch(fetch: Any) -> None:
    """Register ``fetch()`` (-> :func:`bound_entries`' value) as the source of bounds being
    computed elsewhere: the next cache miss of :func:`scenario_bound` waits for it and keeps its
    entries (a failing fetch is ignored: the bound is then computed here)."""
    _PENDING.append(fetch)


def clear_prefetch() -> None:
    """Forget fetches never drained (the helper that computes them is gone)."""
    _PENDING.clear()


def _drain() -> None:
    while _PENDING:
        fetch = _PENDING.pop(0)
        try:
            entries = fetch()
        except Exception:  # the helper failed: the bounds are computed here
            continue
        for key, entry in entries:
            if key not in _CACHE:
                _remember(key, entry)


def warm_kernels() -> None:
    """Load the compiled kernels (numba's cache) on a tiny model, so a later call pays nothing."""
    if not _use_kernels():  # pragma: no cover
        return
    from .bound_kernels import budget_loop, covariance_loop

    phi, h = _csr(np.eye(3)), _csr(np.array([[1.0, 0.0, 0.0]]))
    gains = np.empty((1, 1, 3))
    covariance_loop(*phi, *h, np.zeros((3, 3)), np.ones(1), np.eye(3), np.empty((2, 3)), gains)
    budget_loop(*phi, *h, gains, np.eye(3), np.zeros((3, 3, 3)), np.zeros((1, 3)))


def scenario_bound(sc: Any, information: str = "torqued") -> tuple[LinearErrorModel, CovarianceRun, AlignmentBound]:
    """Error model, covariance recursion and :class:`AlignmentBound` of a scenario for one
    information set (:data:`INFORMATION_SETS`).

    The recursion depends only on the noise model, the site, the step, the length and the
    prior, so it is cached (the last few scenarios) across calls; entries may come from a
    :func:`prefetch`.
    """
    key, channels = _bound_key(sc, information)
    gyro, accel, gb, ab, notes = channels
    hit = _CACHE.get(key)
    if hit is None and _PENDING:
        _drain()
        hit = _CACHE.get(key)
    if hit is None:
        hit = _remember(key, _bound_entry(sc, information, channels))
    model, cov, _ = hit

    def budget(entry: list[Any] = hit) -> Array:  # the budget, once per cached recursion
        if entry[2] is None:
            entry[2] = error_budget(entry[0], entry[1])
        return entry[2]  # type: ignore[no-any-return]

    info = {"states": model.n_states, "state_names": list(model.state_names), "flicker": model.flicker,
            "step_s": model.dt_s, "prior_deg": [p * RAD_TO_DEG for p in sc.prior_rad], "notes": notes,
            "not_modelled": "scale-factor and mounting errors (documented standing errors), base motion"}
    bound = AlignmentBound(time_s=np.arange(sc.n_steps + 1) * sc.dt_s, std_rad=cov.std_rad, budget_source=budget,
                           sources=model.sources, tolerance_rad=sc.tolerance_rad, confidence=sc.confidence,
                           omega_n_rad_s=sc.site.omega_n, screens=_screens(sc, gyro, accel, gb, ab),
                           model_info=info, information=information)
    return model, cov, bound
