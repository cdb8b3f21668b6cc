"""Shared helpers of the lot tests (imported as ``lot_helpers``, as tests/io does with io_helpers)."""

from __future__ import annotations

from collections.abc import Mapping

from inertia_cli.units import DEG_TO_RAD, DPH_TO_RAD_S, RTHOUR_TO_RTS, UG_TO_M_S2

#: The synthesized lots' nominal coefficients (SI): gyro N 0.001 deg/sqrt(h), B 0.003 deg/h;
#: accelerometer N 20 ug/sqrt(Hz), B 5 ug.
GYRO_N = 0.001 * DEG_TO_RAD / RTHOUR_TO_RTS
GYRO_B = 0.003 * DPH_TO_RAD_S
ACCEL_N = 20 * UG_TO_M_S2
ACCEL_B = 5 * UG_TO_M_S2


def nb_model(n: Mapping[str, float] | None = None, b: Mapping[str, float] | None = None):  # type: ignore[no-untyped-def]
    """A six-channel white + flicker (N, B) model at the nominal values, with per-channel
    overrides ``n`` / ``b`` (channel -> SI value)."""
    from inertia_cli.noise.model import ChannelNoise, NoiseModel, Term

    n, b = dict(n or {}), dict(b or {})
    chans = {}
    for ch in ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"):
        kind = ch.split("_")[0]
        nom_n, nom_b = (GYRO_N, GYRO_B) if kind == "gyro" else (ACCEL_N, ACCEL_B)
        chans[ch] = ChannelNoise(kind, {"N": Term(n.get(ch, nom_n)), "B": Term(b.get(ch, nom_b))})
    return NoiseModel(chans)
