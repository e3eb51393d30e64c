"""Atomic run-directory writes (mpm/io.py): an interrupt that arrives while a file is being
written is held until the file is whole and in place, then raised as usual."""
import signal

import numpy as np
import pytest

from mpm import io


def test_an_interrupt_during_a_write_waits_for_the_file(tmp_path):
    """SIGINT sent from inside the writer (as a Ctrl-C or a terminate_as_interrupt SIGTERM
    lands mid-write): the .npz is complete and readable, no temporary file is left, and the
    KeyboardInterrupt comes after the write."""
    path = tmp_path / "a.npz"

    def writer(fh):
        signal.raise_signal(signal.SIGINT)          # arrives now, handled after the write
        np.savez(fh, x=np.arange(10.0))

    with pytest.raises(KeyboardInterrupt):
        io.write_atomic(path, writer)
    assert np.array_equal(np.load(path)["x"], np.arange(10.0))
    assert [p.name for p in tmp_path.iterdir()] == ["a.npz"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_failed_write_leaves_nothing_and_no_signal_is_lost(tmp_path):
    calls = []
    previous = signal.signal(signal.SIGTERM, lambda signum, frame: calls.append(signum))
    try:
        def writer(fh):
            signal.raise_signal(signal.SIGTERM)
            raise OSError("disk full")
        with pytest.raises(OSError, match="disk full"):
            io.write_atomic(tmp_path / "b.json", writer)
        assert calls == [signal.SIGTERM]            # delivered once, after the block
        assert list(tmp_path.iterdir()) == []
    finally:
        signal.signal(signal.SIGTERM, previous)


def test_the_handlers_are_put_back_after_many_writes(tmp_path):
    before = (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM))
    for k in range(50):
        io.write_atomic(tmp_path / f"{k}.bin", lambda fh: fh.write(b"x"))
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
