"""Allan-fit versus PSD-fit cross-check, term by term (``docs/psd-fit.md`` section 5).

The two identifications see the data differently (Allan variance through octave-wide
filters, the PSD bin by bin), so agreement is evidence that both fits are right, and a
disagreement points to a misfit, structure the terms lack (a filter, a hump) or a
non-stationary record. For each term present in both fits:

* both ``fitted``: z = ln(c_psd / c_avar) / sqrt(s_avar^2 + s_psd^2), s the half-width of each
  68 % interval in ln c (for an interval reaching 0, its half-width relative to the value);
  ``agree`` when |z| <= 3 (research note s. 7). The test ignores the positive correlation of
  two estimates from the same data, so it errs towards ``agree``; two 68 % intervals that
  overlap always agree (|z| <= sqrt 2 then).
* one ``fitted``, the other an ``upper-bound`` U: z = ln(c_fitted / U) / s_fitted; ``agree``
  unless the fitted value lies more than 3 s above the other method's 95 % bound.
* both ``upper-bound``: neither method sees the term; ``agree`` (z null).
"""

from __future__ import annotations

import math
from typing import Any

from ..model import TERM_NAMES, ChannelNoise

__all__ = ["cross_check", "Z_AGREE", "disagreements"]

#: |z| above which the two estimates disagree.
Z_AGREE = 3.0


def _log_halfwidth(value: float, ci: tuple[float, float] | None) -> float:
    if ci is None or value <= 0:
        return math.inf
    lo, hi = ci
    if lo > 0:
        return 0.5 * math.log(hi / lo)
    return 0.5 * (hi - lo) / value


def cross_check(avar: ChannelNoise, psd: ChannelNoise) -> dict[str, Any]:
    """``{term: {"avar", "psd", "ratio", "agree", "z", "avar_status", "psd_status", "avar_ci68",
    "psd_ci68"}}``.

    ``avar`` / ``psd`` are the two fits of one channel; terms ``absent`` in either are left
    out. ``ratio`` = psd / avar (values, i.e. bounds for ``upper-bound`` terms; null when the
    Allan value is 0).
    """
    out: dict[str, Any] = {}
    for name in TERM_NAMES:
        a, p = avar.terms[name], psd.terms[name]
        if a.status == "absent" or p.status == "absent":
            continue
        z: float | None = None
        if a.status == "fitted" and p.status == "fitted":
            s = math.hypot(_log_halfwidth(a.value, a.ci68), _log_halfwidth(p.value, p.ci68))
            if a.value > 0 and p.value > 0 and math.isfinite(s) and s > 0:
                z = math.log(p.value / a.value) / s
            agree = z is None or abs(z) <= Z_AGREE
        elif a.status == "fitted" or p.status == "fitted":
            fit, bound = (a, p) if a.status == "fitted" else (p, a)
            s = _log_halfwidth(fit.value, fit.ci68)
            if fit.value > 0 and bound.value > 0 and math.isfinite(s) and s > 0:
                z = math.log(fit.value / bound.value) / s  # > 0: the fitted value lies above the bound
            agree = z is None or z <= Z_AGREE
        else:
            agree = True
        out[name] = {
            "avar": a.value,
            "psd": p.value,
            "ratio": p.value / a.value if a.value > 0 else None,
            "agree": bool(agree),
            "z": z,
            "avar_status": a.status,
            "psd_status": p.status,
            "avar_ci68": list(a.ci68) if a.ci68 is not None else None,
            "psd_ci68": list(p.ci68) if p.ci68 is not None else None,
        }
    return out


def disagreements(channel: ChannelNoise) -> list[str]:
    """Terms whose cross-check says ``agree: false`` (empty without a cross-check)."""
    cc = channel.cross_check or {}
    return [t for t in TERM_NAMES if t in cc and not cc[t].get("agree", True)]
