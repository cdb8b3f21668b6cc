"""Platform-INS initial alignment on a stationary pad: physics, two-stage and optimization
aligners, metrics and Monte Carlo (issue 5). See ``docs/alignment.md``."""

from .scenario import NoiseSpec, Scenario, apply_overrides
from .simulate import AlignerResult, AlignmentResult, simulate_alignment

__all__ = ["NoiseSpec", "Scenario", "apply_overrides", "AlignerResult", "AlignmentResult", "simulate_alignment"]
