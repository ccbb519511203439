# sbotlab workflow configuration.
# `scale` picks one of config/scales/{test,quick,paper}.yaml; any key set here
# (or with `snakemake --config key=value`) overrides that scale's value.
scale: quick

