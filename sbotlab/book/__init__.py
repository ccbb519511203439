"""Layer 9: the Jupyter Book's machinery (its DAG, execution and build, the chapters' helpers), the scorecard
and the reference build's record."""
