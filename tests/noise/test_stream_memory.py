"""Memory of the streamed fit (issue 13): bounded by the chunk size and the accumulators'
budgets, not by the record length.

tracemalloc counts numpy's array memory exactly (what the accumulators and their temporaries
hold; not the interpreter's libraries). Quadrupling the record from 2^20 to 2^22 samples
(8 to 32 MB of float64 per channel) must not move the peak by more than the bounded tables'
growth (the health screen's block sums and the noise-identification decimations: ~1 MB here);
holding any whole-record array would add at least 24 MB. The absolute peak (~22 MB measured
with a 4 MiB Allan budget) is bounded at 48 MB: the flicker integration the PSD fit used to
run took ~200 MB of temporaries by itself."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from inertia_cli.health import HealthScreen
from inertia_cli.io.stream import ChunkStream
from inertia_cli.io.writer import write_hdf5
from inertia_cli.model import Recording
from inertia_cli.noise.fit_stream import ScreenAccumulator, fit_streamed


def _peak_mb(path: str) -> float:
    tracemalloc.start()
    try:
        with ChunkStream(path, chunk_rows=1 << 16) as st:
            screen = ScreenAccumulator(HealthScreen(st.channels, st.sample_rate_hz))
            fit_streamed(st, extra=[screen], memory_bytes=4 << 20)
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::inertia_cli.errors.InertiaWarning")  # the model fit of this short record is poor; not the point
def test_streamed_fit_peak_does_not_grow_with_the_record(tmp_path, rng) -> None:
    paths = {}
    for n in (1 << 14, 1 << 20, 1 << 22):
        y = 1e-5 * rng.standard_normal(n) + 1e-9 * np.cumsum(rng.standard_normal(n))
        paths[n] = str(tmp_path / f"rec{n}.h5")
        write_hdf5(Recording.from_uniform({"gyro_z": y}, 100.0), paths[n])
    del y
    _peak_mb(paths[1 << 14])  # first use: imports, caches and compiled kernels are not the pass
    short, long = _peak_mb(paths[1 << 20]), _peak_mb(paths[1 << 22])
    assert long - short < 4.0, (short, long)
    assert long < 48.0, long
