"""Recording health: outliers, bias steps, non-stationarity, stuck / clipped runs, gyro units.

A streaming screen of a recording at rest, run by ``inertia info``, ``ingest``, ``fit``,
``predict`` and ``qualify`` before anything is fitted. :class:`HealthScreen` takes the chunks
the readers produce (``update(time_s, channels)``, SI units) and re-blocks them into frames of
:data:`FRAME_SAMPLES`, so its result does not depend on the chunk size and its memory is a
frame plus per-block sums (at most :data:`MAX_BLOCKS` of them per channel: blocks are merged in
pairs beyond that). :meth:`HealthScreen.finish` returns a frozen :class:`RecordingHealth`.
:func:`screen_recording` runs it over an in-memory :class:`~inertia_cli.model.Recording`;
:func:`remove_outliers` replaces the flagged samples by linear interpolation.

The checks, their statistics and false-alarm rates are documented in ``docs/health.md``;
the constants of the modules below are the single source of those numbers. Each statistical
check holds a family-wise false-alarm rate of :data:`ALPHA` per channel.

Layout
------
================  ======================================================================
``result``        the frozen result types (:class:`RecordingHealth`, :class:`ChannelHealth`,
                  :class:`Finding`, ...), :data:`ALPHA`, :func:`health_dict`
``blocks``        frame and block sizes; the bounded per-block sums (``BlockSums``)
``outliers``      robust z against the local median; the candidate store
``steps``         bias steps against the Allan deviation at the step's scale
``stationarity``  segment Allan variances, F test
``runs``          stuck and clipped runs of identical samples
``channel``       one channel's streaming state: a frame through the checks, the result
``screen``        :class:`HealthScreen` (findings, verdict, gyro units), :func:`screen_recording`
``policy``        what the commands do with it: :func:`remove_outliers`,
                  :func:`screen_for_fit`, :func:`check_outlier_policy`,
                  :func:`declared_units_of`
================  ======================================================================
"""

from __future__ import annotations

# the public names, and every constant and type alias as importable from here as before the split
from .blocks import BLOCK_SAMPLES, FRAME_BLOCKS, FRAME_SAMPLES, MAX_BLOCKS, SUB_BLOCK_SAMPLES, WITHIN_BLOCK_TAUS
from .outliers import (CANDIDATE_Z, CLEAN_Z, MAX_BLOCK_LEVEL, MAX_CANDIDATES, MEDIAN_STRIDE, MIN_OUTLIER_LSB,
                       outlier_threshold)
from .policy import (OUTLIER_POLICIES, OutlierPolicy, check_outlier_policy, declared_units_of, remove_outliers,
                     screen_for_fit)
from .result import (ALPHA, N_LISTED, ChannelHealth, Finding, Outlier, RecordingHealth, Run, Severity,
                     StationarityTest, Step, Verdict, health_dict)
from .runs import MAX_REPEAT_PROBABILITY, MIN_RUN_SAMPLES
from .screen import BAD_FRACTION, HealthScreen, screen_recording
from .stationarity import N_SEGMENTS, STATIONARITY_MIN_BLOCKS, STATIONARITY_MIN_CLUSTERS, STATIONARITY_MIN_SPREAD
from .steps import STEP_MIN_WINDOWS, STEP_MIN_Z

__all__ = [
    "ALPHA",
    "ChannelHealth",
    "Finding",
    "HealthScreen",
    "Outlier",
    "RecordingHealth",
    "Run",
    "StationarityTest",
    "Step",
    "outlier_threshold",
    "remove_outliers",
    "screen_recording",
    "health_dict",
    "OUTLIER_POLICIES",
    "check_outlier_policy",
    "declared_units_of",
    "screen_for_fit",
]
