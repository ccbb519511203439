"""The machine a timing was measured on, in words (recorded beside every measured time).

Imported by the benchmark, the estimator and the selection (whose chunks
record the machine beside their evaluation time).  JAX is imported only when
a device is described.
"""
from __future__ import annotations

import platform
import sys


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo, else what ``platform`` knows."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def device_description() -> str:
    """JAX's first device: platform and kind, e.g. ``gpu:NVIDIA H100``."""
    import jax

    d = jax.devices()[0]
    kind = getattr(d, "device_kind", "") or ""
    return f"{d.platform}:{kind}" if kind else str(d.platform)


def description() -> str:
    """A one-line description of the machine for timing records: CPU, JAX device platform, Python."""
    try:
        import jax

        device = jax.devices()[0].platform
    except Exception:  # pragma: no cover - jax always importable here
        device = "?"
    return f"{cpu_model()}; jax device {device}; python {sys.version.split()[0]}"
