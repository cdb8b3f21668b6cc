"""The health screen's result types (frozen dataclasses) and their JSON form.

:class:`RecordingHealth` is what :meth:`~inertia_cli.health.HealthScreen.finish` returns: per
channel a :class:`ChannelHealth` (outliers, steps, stationarity tests, runs) and the
:class:`Finding` list, worst first, from which the verdict follows. The JSON keys are documented
in ``docs/health.md`` (section JSON).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "ALPHA",
    "N_LISTED",
    "ChannelHealth",
    "Finding",
    "Outlier",
    "RecordingHealth",
    "Run",
    "Severity",
    "StationarityTest",
    "Step",
    "Verdict",
    "clean_text",
    "health_dict",
    "untested_min_samples",
    "untested_text",
]

Severity = Literal["warning", "bad"]
Verdict = Literal["ok", "warning", "bad"]

#: Family-wise false-alarm rate of each of the four statistical checks (outliers, steps,
#: stationarity, stuck runs) on one channel of clean, stationary noise: a clean channel is
#: flagged by any of them with probability at most 4 ALPHA = 2 %.
ALPHA: float = 0.005
#: Worst outliers, steps and runs listed per channel.
N_LISTED: int = 10


@dataclass(frozen=True)
class Outlier:
    """A flagged sample: its index, time [s], value [SI] and robust z (deviation / noise scale)."""

    index: int
    time_s: float
    value: float
    z: float


@dataclass(frozen=True)
class Step:
    """A bias step at sample ``index`` (time ``time_s``): ``size`` [SI] = mean after - mean
    before over windows of ``window_s`` each side; ``z`` = size / its standard deviation
    sqrt(2) * ADEV(window_s)."""

    index: int
    time_s: float
    size: float
    z: float
    window_s: float


@dataclass(frozen=True)
class StationarityTest:
    """Homogeneity of the Allan variance at ``tau_s`` over the segments.

    ``f_stat`` is between- over within-segment variance of ln AVAR, ``p_value`` its F(J-1, J)
    tail probability, ``spread`` the estimated true segment-to-segment standard deviation of
    ln AVAR, ``adev_ratio`` the largest over the smallest segment ADEV, ``flagged`` whether it
    counts as non-stationary (Bonferroni over the tested taus, and ``spread`` >=
    :data:`~inertia_cli.health.stationarity.STATIONARITY_MIN_SPREAD`).
    """

    tau_s: float
    f_stat: float
    p_value: float
    spread: float
    adev_ratio: float
    flagged: bool


@dataclass(frozen=True)
class Run:
    """A run of ``n_samples`` identical samples (``value`` [SI]) from sample ``index``:
    ``kind`` "clipped" when it sits at the channel's extreme, else "stuck"."""

    kind: Literal["stuck", "clipped"]
    index: int
    time_s: float
    n_samples: int
    value: float


@dataclass(frozen=True)
class ChannelHealth:
    """Health of one channel.

    ``outlier_index`` holds the indices of every flagged sample (read-only int64, sorted);
    ``worst_outliers`` the largest few. ``noise_sigma`` is the robust per-sample standard
    deviation (MAD about the local median) [SI], ``outlier_threshold_z`` the family-wise robust z
    threshold for this channel's length. ``stationary`` is True when no tested tau was flagged
    (also when none could be tested: ``stationarity`` is then empty).
    """

    channel: str
    unit: str
    n_samples: int
    noise_sigma: float
    outlier_threshold_z: float
    outlier_index: NDArray[np.int64]
    worst_outliers: tuple[Outlier, ...]
    outliers_truncated: bool
    steps: tuple[Step, ...]
    step_windows_s: tuple[float, ...]
    stationarity: tuple[StationarityTest, ...]
    runs: tuple[Run, ...]
    n_runs: int
    run_min_samples: int | None

    @property
    def outliers(self) -> int:
        """Number of flagged samples."""
        return int(self.outlier_index.size)

    @property
    def outlier_rate(self) -> float:
        """Flagged samples / samples."""
        return self.outliers / self.n_samples if self.n_samples else 0.0

    @property
    def stationary(self) -> bool:
        """No tested tau flagged (True also when the record was too short to test: see
        :attr:`stationarity_tested`)."""
        return not any(s.flagged for s in self.stationarity)

    @property
    def stationarity_tested(self) -> bool:
        """Whether the record was long enough for the stationarity test (any tau tested)."""
        return bool(self.stationarity)

    @property
    def steps_tested(self) -> bool:
        """Whether the record was long enough for the step test (any window tested)."""
        return bool(self.step_windows_s)

    def run_samples(self, kind: str) -> int:
        """Samples in the reported runs of one kind (``stuck`` or ``clipped``)."""
        return sum(r.n_samples for r in self.runs if r.kind == kind)

    def to_dict(self) -> dict[str, Any]:
        """JSON object (SI units), the ``channels.<ch>.health`` of ``inertia info --json``."""
        return {
            "outliers": self.outliers,
            "outlier_rate": self.outlier_rate,
            "outlier_threshold_z": self.outlier_threshold_z,
            "outliers_truncated": self.outliers_truncated,
            "worst_outliers": [vars(o) for o in self.worst_outliers],
            "noise_sigma": self.noise_sigma,
            "steps": len(self.steps),
            "steps_tested": self.steps_tested,
            "step_list": [vars(s) for s in self.steps[:N_LISTED]],
            "step_windows_s": list(self.step_windows_s),
            "stationary": self.stationary,
            "stationarity_tested": self.stationarity_tested,
            "stationarity": [vars(s) for s in self.stationarity],
            "stuck_runs": sum(1 for r in self.runs if r.kind == "stuck"),
            "clipped_runs": sum(1 for r in self.runs if r.kind == "clipped"),
            "run_min_samples": self.run_min_samples,
            "runs": [vars(r) for r in self.runs[:N_LISTED]],
        }


@dataclass(frozen=True)
class Finding:
    """One thing the screen found: ``check`` is outliers, steps, stationarity, stuck, clipped or
    units; ``channel`` is None for a finding about several channels."""

    check: str
    channel: str | None
    severity: Severity
    message: str

    def to_dict(self) -> dict[str, Any]:
        return {"check": self.check, "channel": self.channel, "severity": self.severity, "message": self.message}


@dataclass(frozen=True)
class RecordingHealth:
    """The health screen of a recording: per-channel results and the findings, worst first."""

    channels: Mapping[str, ChannelHealth]
    findings: tuple[Finding, ...]
    alpha: float = ALPHA

    @property
    def verdict(self) -> Verdict:
        """``bad`` if any finding is bad, ``warning`` if any finding, else ``ok``."""
        sev = {f.severity for f in self.findings}
        return "bad" if "bad" in sev else ("warning" if sev else "ok")

    @property
    def outliers(self) -> int:
        """Flagged samples over all channels."""
        return sum(c.outliers for c in self.channels.values())

    def untested(self) -> dict[str, tuple[str, ...]]:
        """The checks that could not run on some channels because the record is too short:
        ``{"steps": channels, "stationarity": channels}`` (only the checks with any)."""
        out: dict[str, tuple[str, ...]] = {}
        for check, tested in (("steps", lambda c: c.steps_tested), ("stationarity", lambda c: c.stationarity_tested)):
            names = tuple(n for n, c in self.channels.items() if not tested(c))
            if names:
                out[check] = names
        return out

    def to_dict(self) -> dict[str, Any]:
        """The top-level ``health`` object of ``inertia info --json``."""
        return {"verdict": self.verdict, "alpha": self.alpha, "findings": [f.to_dict() for f in self.findings],
                "untested": [{"check": k, "channels": list(v), "min_samples": untested_min_samples(k)}
                             for k, v in self.untested().items()]}

    def summary(self) -> str:
        """One line: the verdict and the findings (and what was not tested), for warnings and notes."""
        head = f"recording health: {self.verdict}"
        more = untested_text(self.to_dict()["untested"], len(self.channels))
        if more:
            head += f" ({more})"
        if not self.findings:
            return head
        return f"{head}: " + "; ".join(f.message for f in self.findings)


def untested_min_samples(check: str) -> int:
    """The record length [samples] that ``check`` ("steps" or "stationarity") needs to run."""
    from .blocks import BLOCK_SAMPLES
    from .stationarity import N_SEGMENTS, STATIONARITY_MIN_BLOCKS
    from .steps import STEP_MIN_WINDOWS

    if check == "steps":
        return STEP_MIN_WINDOWS * BLOCK_SAMPLES
    return 2 * N_SEGMENTS * STATIONARITY_MIN_BLOCKS * BLOCK_SAMPLES


_CHECK_WORDS = {"outliers": "outliers", "steps": "steps", "stationarity": "non-stationarity",
                "runs": "stuck runs", "units": "unit problems"}


def untested_text(untested: Sequence[Mapping[str, Any]], n_channels: int) -> str:
    """"untested (record too short): steps (needs 16384 samples)" from the JSON ``untested``
    list (empty string when everything ran); names the channels when not all of them."""
    if not untested:
        return ""
    parts = []
    for u in untested:
        word = _CHECK_WORDS.get(str(u.get("check")), str(u.get("check")))
        chans = list(u.get("channels") or [])
        where = "" if len(chans) >= n_channels else f" on {', '.join(chans)}"
        parts.append(f"{word}{where} (needs {u.get('min_samples')} samples)")
    return "untested, the record is too short: " + ", ".join(parts)


def clean_text(untested: Sequence[Mapping[str, Any]], n_channels: int) -> str:
    """"no outliers, steps, ... or unit problems" naming only the checks that ran on every channel,
    then what was not tested: the words for a recording with no finding."""
    skip = {str(u.get("check")) for u in untested if len(u.get("channels") or []) >= n_channels}
    words = [w for k, w in _CHECK_WORDS.items() if k not in skip]
    text = "no " + (", ".join(words[:-1]) + " or " + words[-1] if len(words) > 1 else words[0])
    more = untested_text(untested, n_channels)
    return text + ("; " + more if more else "")


def health_dict(health: RecordingHealth) -> dict[str, Any]:
    """Everything as one JSON object: the verdict and findings plus ``channels.<ch>`` results."""
    d = health.to_dict()
    d["channels"] = {n: c.to_dict() for n, c in health.channels.items()}
    return d

