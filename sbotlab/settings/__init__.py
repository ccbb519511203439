"""Layer 2: the workflow config (schema, scales, checks), its typed sections (one frozen dataclass per stage),
the reconstruction variants, and the command-line checks every command shares.  JAX-free."""
