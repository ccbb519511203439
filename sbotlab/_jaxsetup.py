"""Process-wide JAX set-up, imported before jax itself.

One evaluation job uses one CPU core (XLA single-threaded) so that
``snakemake --cores N`` runs N jobs side by side without oversubscription.
Set ``XLA_FLAGS`` yourself to override.
"""
import os

os.environ.setdefault(
    "XLA_FLAGS",
    "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1",
)
# Keep JAX quiet about the absent GPU on CPU-only machines.
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")

import jax  # noqa: E402

jax.config.update("jax_enable_x64", False)
_cache = os.environ.get("SBOTLAB_JAX_CACHE")
if _cache:
    # Persistent compilation cache: reuses compiled kernels across processes.
    jax.config.update("jax_compilation_cache_dir", _cache)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
