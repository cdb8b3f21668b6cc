"""The raw-chunk reader's two un-shuffle paths (numpy, compiled) against h5py's own read."""

from __future__ import annotations

import os
from pathlib import Path

import h5py
import numpy as np
import pytest

from inertia_cli.io import hdf5_chunks


@pytest.mark.parametrize("compiled", [False, True])  # numpy copies / compiled loop
def test_unshuffle_paths_equal_h5py_bit_for_bit(tmp_path: Path, rng: np.random.Generator,
                                                 monkeypatch: pytest.MonkeyPatch, compiled: bool) -> None:
    # every byte pattern matters (signs, exponents, NaN payloads): random 64-bit words
    n, chunk = 5 * 4096 + 123, 4096
    words = rng.integers(0, 2**63, size=n, dtype=np.int64).view(np.uint64) ^ np.uint64(1 << 63)
    words[::7] |= np.uint64(0x7FF0_0000_0000_0001)  # NaNs with payloads
    path = tmp_path / "s.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("v", data=words.view("<f8"), chunks=(chunk,), shuffle=True, compression="gzip")
    calls: list[int] = []
    real = hdf5_chunks._unshuffle
    monkeypatch.setattr(hdf5_chunks, "_unshuffle", lambda raw, k, _: calls.append(k) or real(raw, k, compiled))
    with h5py.File(path, "r") as f:
        truth = f["v"][:].view(np.uint64)
        fd = os.open(path, os.O_RDONLY)
        try:
            fds = hdf5_chunks.FastDataset.open(f["v"], fd)
            assert fds is not None and fds.shuffle and fds.deflate
            whole = fds.read(0, n).view(np.uint64)
            part = fds.read(1234, 3 * chunk + 17).view(np.uint64)  # across chunk boundaries
        finally:
            os.close(fd)
    assert calls and set(calls) == {chunk}  # every chunk went through the path under test
    np.testing.assert_array_equal(truth, words)
    np.testing.assert_array_equal(whole, truth)
    np.testing.assert_array_equal(part, truth[1234 : 3 * chunk + 17])
