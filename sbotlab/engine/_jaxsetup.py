"""JAX configuration shared by the engine modules (XLA_FLAGS are set in sbotlab/__init__)."""
import os

import jax

jax.config.update("jax_enable_x64", False)
_cache = os.environ.get("SBOTLAB_JAX_CACHE")
if _cache:
    # Persistent compilation cache: reuses compiled kernels across processes (tests, reruns).  Every
    # kernel is kept, the small ones too: a process compiles hundreds of small ones (eager operations),
    # which together cost more than reading them back.
    jax.config.update("jax_compilation_cache_dir", _cache)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
