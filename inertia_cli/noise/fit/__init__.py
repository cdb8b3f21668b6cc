"""IEEE Std 952 noise-model fit, with uncertainty: one estimator per module, one result type.

Model (``docs/noise-model.md``, conventions in ``docs/conventions.md``)::

    AVAR(tau) = 3 Q^2/tau^2 + N^2/tau + (2 ln 2/pi) B^2 + K^2 tau/3 + R^2 tau^2/2
                [+ sum_k AVAR_GM(tau; sigma_k, tau_c_k)]

It is linear in theta = (Q^2, N^2, B^2, K^2, R^2) (and in sigma_k^2 for fixed tau_c_k).

Layout
------
=====================  =================================================================
``result``             the shared types: :class:`ChannelData` (an estimator's input) and
                       :class:`ChannelFit` (its result; :class:`AvarFit` adds the weighted
                       fit's internals)
``common``             term names, noise exponents, closed forms, option checks
``spectral``           covariance model of overlapping AVAR points (EDF, correlation)
``allan_gls``          the Allan-variance fit (``method="weighted"``): log-AVAR GLS
``log_gls``            its solver (Gauss-Newton over NNLS steps) and the log-point statistics
``adequacy``           does the model explain the measured curve (verdict, ratios)
``readoffs``           the classic single-point read-offs (``method="ieee-points"``)
``psd``                the log-PSD regression (``method="psd"``, issue 10)
``cross_check``        the Allan / PSD estimates side by side
``bootstrap``          parametric-bootstrap intervals for the weighted fit
``observability``      why a term is an ``upper-bound`` (message wording)
``orchestrate``        which method, which channels, intervals: :func:`fit_noise_model`,
                       :func:`fit_recording`
=====================  =================================================================

The estimator contract
----------------------
An estimator is a module with a function ::

    estimate(data: ChannelData, *, terms: Sequence[str] = FIT_TERMS, **options) -> ChannelFit

- ``data`` (:class:`~.result.ChannelData`) is one channel's statistics, built by the
  orchestration: name and kind, ``sample_rate_hz``, ``n_samples``, the overlapping Allan
  variance points ``tau_s`` / ``avar`` / ``m`` (octave grid from a recording; a table's taus,
  thinned), optionally their 68 % deviation interval ``dev_lo`` / ``dev_hi``, the rate
  ``samples`` themselves (None when the fit starts from an Allan table) and spectral
  ``lines`` (objects with ``frequency_hz`` and ``amplitude``). All SI.
- ``terms`` are the IEEE terms to estimate (a subset of ``Q N B K R``); the others must come
  back ``absent``. ``options`` are keyword-only and estimator-specific (the Allan fit takes
  ``gauss_markov``, ``correlated``, ``edf_func``).
- It returns a :class:`~.result.ChannelFit`: for each of the five names ``value`` (the
  coefficient, SI), ``ci68``, ``status`` (``fitted`` / ``upper-bound`` / ``absent``) and
  ``message``; ``gauss_markov`` terms; the points used (``tau_s``, ``avar``) and the model
  there (``model_avar``, or None); ``notes``; and ``fit_info()``, the JSON ``fit`` block,
  whose ``method`` key names the estimator. It raises
  :class:`~inertia_cli.errors.InsufficientDataError` or :class:`~inertia_cli.errors.FitError`
  (exit 4) when the data cannot support the model, never prints and draws randomness only
  from an ``rng`` option.

The orchestration (:func:`fit_noise_model`) chooses the estimator from ``method``
(:data:`METHODS`), builds the :class:`ChannelData` of every selected channel and turns each
result into a :class:`~inertia_cli.noise.model.ChannelNoise` with
:meth:`ChannelFit.to_channel`. A new estimator is a new module plus one entry there.
"""

from __future__ import annotations

from .bootstrap import bootstrap_intervals
from .common import (FIT_TERMS, GAUSS_MARKOV_COUNTS, TERM_ALPHA, Z95_ONE, EdfFunc, avar_basis, check_gauss_markov,
                     default_edf, design_matrix, gauss_markov_avar)
from .readoffs import ieee_points
from .orchestrate import CI_METHODS, METHODS, FitRun, check_fit_options, fit_noise_model, fit_recording
from .result import AvarFit, ChannelData, ChannelFit, channel_from_fit
from .spectral import AvarProblem
from .allan_gls import fit_avar, point_estimate, sinusoid_avar
from .adequacy import assess as assess_adequacy

#: backward-compatible private names (tests and older callers)
_Problem = AvarProblem
_Z95_ONE = Z95_ONE
_check_gauss_markov = check_gauss_markov
_default_edf = default_edf

__all__ = [
    "FIT_TERMS",
    "TERM_ALPHA",
    "GAUSS_MARKOV_COUNTS",
    "EdfFunc",
    "avar_basis",
    "gauss_markov_avar",
    "design_matrix",
    "AvarFit",
    "ChannelData",
    "ChannelFit",
    "channel_from_fit",
    "AvarProblem",
    "fit_avar",
    "point_estimate",
    "sinusoid_avar",
    "assess_adequacy",
    "ieee_points",
    "bootstrap_intervals",
    "fit_noise_model",
    "fit_recording",
    "FitRun",
    "METHODS",
    "CI_METHODS",
    "check_fit_options",
]
