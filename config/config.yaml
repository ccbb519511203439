# sbotlab workflow configuration.
# `scale` picks one of config/scales/{test,quick,paper}.yaml; any key set here
# (or with `snakemake --config key=value`) overrides that scale's value.
scale: quick
# `chosen: reference` (e.g. `snakemake --cores 2 --config chosen=reference`)
# analyses the committed reference build's controller (reference/paper/
# reference.json) with this scale's settings and runs no evolution or
# selection; its outputs go to data/<scale>-reference/ and the like.  Unset,
# the build analyses the controller it evolves and selects (`evolved`).
