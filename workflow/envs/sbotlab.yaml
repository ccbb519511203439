# For `snakemake --sdm conda`: the same locked environment as `make reproduce`.
# Untested where conda is missing (CI): the tested way is the virtual environment of `make venv`
# (README, "On a cluster or a GPU").
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r ../../requirements.lock
      - -e ../..
