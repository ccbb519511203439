# The sensitivity study of book/sensitivity.md: one variant per open modelling
# choice, each run with the scale's own settings (override sizes on the command
# line).  Use with:  snakemake --cores 2 --configfile config/sensitivity.yaml
# Angles are radians, as in sbotlab.engine.world.WorldParams.
variants:
  motor_relative:
    description: "motor noise relative, Z(o) (1 + U[-0.1, 0.1]), instead of Z(o) + U[-0.1, 0.1]"
    world: {motor_noise_relative: true}
  quantised:
    description: "motor commands in 32 steps (0.2 cm/s), camera readings in 50 steps (1 cm of the 50 cm range)"
    world: {motor_levels: 32, camera_levels: 50}
  strict_grip:
    description: "stricter grip geometry: socket gap 0.5 cm (was 1 cm), impact angle within 5 degrees (was 10)"
    world: {socket_gap: 0.5, impact_max: 0.08726646259971647}
  sigma_one:
    description: "mutation offset N(0, 1) instead of N(0, 0.5) (the default before this study)"
    evolution: {mutation_sigma: 1.0}
