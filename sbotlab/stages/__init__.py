"""Layer 7: each workflow stage's computation and its command-line tail (selection, post-evaluation, noise,
phases, robot tests, scalability, run findings and role maps, the sensitivity study).  A stage imports the
layers below, never another stage."""
