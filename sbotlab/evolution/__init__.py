"""Layer 4: the GA as an ask/tell loop (``ga``) and the evolution stage that runs it with checkpoints
(``evolve``)."""
