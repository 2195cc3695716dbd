"""Peak resident memory of one solve, in the process that runs it.

On Linux, writing ``5`` to ``/proc/self/clear_refs`` resets the process's high-water mark of resident
memory (``VmHWM`` in ``/proc/self/status``) to what is resident now, so the mark read after a solve
is the solve's peak: everything the process holds then (interpreter, libraries, a loaded model) plus
what the solve allocated at its worst. Elsewhere the mark cannot be reset and :func:`peak_rss_mib`
falls back to ``getrusage``'s lifetime maximum (``peak_reset`` tells which).
"""

from __future__ import annotations

import resource
import sys
from pathlib import Path

__all__ = ["reset_peak", "peak_rss_mib", "rss_mib"]

_CLEAR_REFS = Path("/proc/self/clear_refs")
_STATUS = Path("/proc/self/status")


def reset_peak() -> bool:
    """Reset this process's peak resident memory to its current size; False where the OS cannot."""
    try:
        _CLEAR_REFS.write_text("5")
        return True
    except OSError:
        return False


def _status_mib(field: str) -> float | None:
    try:
        for line in _STATUS.read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024.0  # kB
    except OSError:
        pass
    return None


def rss_mib() -> float | None:
    """This process's resident memory now in MiB (None where ``/proc`` is missing). A process keeps the
    pages an earlier solve freed, so the peak of a solve minus this, read just before it, is what the solve
    itself added."""
    return _status_mib("VmRSS")


def peak_rss_mib() -> float:
    """This process's peak resident memory in MiB since the last :func:`reset_peak` (or its start)."""
    peak = _status_mib("VmHWM")
    if peak is not None:
        return peak
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # kB on Linux, bytes on macOS
    return peak / (1024.0 * 1024.0) if sys.platform == "darwin" else peak / 1024.0
