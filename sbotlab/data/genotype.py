"""The genotype's layout: the network's sizes (section 4: 11 inputs, 10 hidden neurons, 3 outputs) and
the order of its 263 genes.  It is the schema of every genotype a dataset holds, so it lives with the
datasets' contracts and imports no JAX; ``sbotlab.engine.ctrnn`` decodes it."""
from __future__ import annotations

import math

N_INPUTS = 11
N_HIDDEN = 10
N_OUTPUTS = 3
GENE_RANGE = 10.0  # genes are initialised uniformly in and clipped to [-GENE_RANGE, GENE_RANGE]

# (name, shape), in gene order.  w[j, i] is the weight j -> i.
LAYOUT = (
    ("w_in", (N_INPUTS, N_HIDDEN)),
    ("w_rec", (N_HIDDEN, N_HIDDEN)),
    ("w_out", (N_HIDDEN, N_OUTPUTS)),
    ("tau", (N_HIDDEN,)),
    ("bias", (N_HIDDEN,)),
    ("out_bias", (N_OUTPUTS,)),
)
GENOTYPE_LENGTH = sum(math.prod(shape) for _, shape in LAYOUT)  # 263
