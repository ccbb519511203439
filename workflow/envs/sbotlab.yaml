# For `snakemake --sdm conda`: the same locked environment as `make reproduce`.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r ../../requirements.lock
      - -e ../..
