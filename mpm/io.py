"""Run-directory files, written atomically: to a temporary name in the same folder, then
renamed, so a killed run never leaves a half file that looks finished
(docs/design.md, run directory).
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import subprocess
import tempfile
import threading
from pathlib import Path

import numpy as np


def write_atomic(path, write) -> Path:
    """Write ``path`` through ``write(fh)`` (a binary file) to a temporary name in the same
    folder, then rename it into place; the parent folders are made as needed. An interrupt
    (SIGINT, or SIGTERM with a Python handler) that arrives during the write is held until
    the file is in place (:func:`signals_deferred`): raised inside a library's writer (a
    half-built zipfile.ZipFile) it left a stray "Exception ignored" traceback on stderr."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with signals_deferred():
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            os.fchmod(fd, 0o666 & ~_umask())      # mkstemp makes 0600; a plain file honours umask
            with os.fdopen(fd, "wb") as fh:
                write(fh)
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
    return path


@contextlib.contextmanager
def signals_deferred(signums=(signal.SIGINT, signal.SIGTERM)):
    """Within the block, each of ``signums`` whose handler is Python code (Ctrl-C's default,
    or a handler such as mpm.run.terminate_as_interrupt's) is recorded instead of handled;
    on leaving, the handlers are put back and each recorded signal is handed to its own
    handler, once. One forwarding handler serves while they are swapped in and out, so a
    signal that arrives between two swaps is recorded (or, after the block, forwarded) and
    never lost or left trapped. Signals left at SIG_DFL or SIG_IGN, and every signal
    outside the main thread (where Python cannot set handlers), are not touched."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in signums if callable(signal.getsignal(s))}
    caught, active = [], [True]

    def hold(signum, frame):
        if active[0]:
            caught.append(signum)
        else:
            previous[signum](signum, frame)

    try:
        for s in previous:
            signal.signal(s, hold)
        yield
    finally:
        active[0] = False
        for s, handler in previous.items():
            signal.signal(s, handler)
        for s in dict.fromkeys(caught):
            previous[s](s, None)


def _umask() -> int:
    """The process's umask (read without changing it where /proc says it)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def jsonable(obj):
    """``obj`` with numpy scalars and paths made plain JSON values: NaN as None,
    infinities as the strings "inf" / "-inf" (what :func:`write_json` stores)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        value = float(obj)
        return value if math.isfinite(value) else None if math.isnan(value) else str(value)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_text(path, text: str) -> Path:
    """A text file written atomically."""
    return write_atomic(path, lambda fh: fh.write(text.encode()))


def write_json(path, obj) -> Path:
    """JSON with numpy scalars converted; infinities as the strings "inf" / "-inf"."""
    return write_text(path, json.dumps(jsonable(obj), indent=2, sort_keys=False) + "\n")


def read_json(path) -> dict:
    return json.loads(Path(path).read_text())


def write_csv(path, columns: dict[str, np.ndarray]) -> Path:
    """A CSV with one header line and one column per key (full double precision)."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[k], dtype=float) for k in names]) if names else np.empty((0, 0))
    def write(fh):
        fh.write((",".join(names) + "\n").encode())
        np.savetxt(fh, data, delimiter=",", fmt="%.10g")
    return write_atomic(path, write)


def save_npz(path, **arrays) -> Path:
    """Compressed npz written atomically."""
    return write_atomic(path, lambda fh: np.savez_compressed(fh, **arrays))


def write_run_files(out, *, final: dict | None = None, snapshots: dict | None = None,
                    series: dict | None = None, profile: dict | None = None,
                    run: dict | None = None, metrics: dict | None = None) -> Path:
    """Write the given files of the run directory ``out`` (docs/design.md, run directory),
    each atomically.

    The one writer of the run-directory contract, for both engines: ``final`` (arrays) ->
    ``final.npz``; ``snapshots`` ({name: arrays}) -> ``snapshots/<name>.npz``; ``series`` and
    ``profile`` (columns) -> ``series.csv`` and ``profile.csv``; ``run`` -> ``run.json``;
    ``metrics`` -> ``metrics.json``, written last (its presence marks a finished run).
    """
    out = Path(out)
    for name, arrays in (snapshots or {}).items():
        save_npz(out / "snapshots" / f"{name}.npz", **arrays)
    if final is not None:
        save_npz(out / "final.npz", **final)
    if series is not None:
        write_csv(out / "series.csv", series)
    if profile is not None:
        write_csv(out / "profile.csv", profile)
    if run is not None:
        write_json(out / "run.json", run)
    if metrics is not None:
        write_json(out / "metrics.json", metrics)
    return out


def package_version() -> str | None:
    """The installed version of granular-collapse, if it is installed."""
    from importlib import metadata
    try:
        return metadata.version("granular-collapse")
    except metadata.PackageNotFoundError:
        return None


def git_commit() -> str | None:
    """The commit of the source tree this package runs from, if it is a git checkout."""
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent,
                             capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    return (out.stdout.strip() or None) if out.returncode == 0 else None
