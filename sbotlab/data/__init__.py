"""Layer 1 (the bottom): the datasets' contracts and input/output, the paper's constants, the genotype's layout and
the definition of a seed.  JAX-free; imports nothing else of sbotlab."""
