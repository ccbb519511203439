"""sbotlab: reproduction of Ampatzis et al., *Evolving Self-Assembly in
Autonomous Homogeneous Robots: Experiments With Two Physical Robots*."""
import os as _os

# One evaluation job uses one CPU core (XLA single-threaded), so that
# `snakemake --cores N` runs N jobs side by side.  Set XLA_FLAGS to override.
# This must happen before JAX is first imported; JAX itself is imported only
# by the modules that need it, which keeps `import sbotlab` (and DAG parsing) fast.
_os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")
# XLA_FLAGS alone still leaves the CPU client one thread per core; PJRT_NPROC
# limits it to one, so wall time equals CPU time.
_os.environ.setdefault("PJRT_NPROC", "1")
_os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")

__version__ = "0.1.0"
