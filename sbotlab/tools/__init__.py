"""Layer 6: the benchmark, the cost estimator and its work formulas, machine facts, the workflow lock, dataset
checks and the reproducibility checks the book runs."""
