# The N-robot study of the chapter "Evolved for N robots": the controller evolved for three robots
# (4 runs x 2,000 generations at the quick scale, about 2 CPU-hours), selected on three-robot trials
# and tested beside the cloned two-robot controller.  Add 4 for four robots (about three times the
# cost per run: `sbotlab estimate --configfile config/swarm.yaml` projects it).  Use with:
#   snakemake --cores 2 --configfile config/swarm.yaml
swarm_evolution:
  n_robots: [3]
