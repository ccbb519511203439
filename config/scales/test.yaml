# CI scale: the whole DAG in a few minutes.  Numbers mean nothing here.
evolution:
  runs: 2
  generations: 6
  population: 100
  n_parents: 5
  copies: 20
  mutation_rate: 0.25
  mutation_sigma: 0.5
  theta_n: 4
  trials_per_duplet: 4
  noise_scale: 1.0
  checkpoint_every: 2
  batch_runs: false      # true: all runs in one job, evaluated together (same results; docs/reproducibility.md)
selection:
  first_generation: 3
  stride: 1
  theta_n: 8
  trials_per_duplet: 2
  chunks: 2
  seed: 1001
  method: racing         # or exhaustive (the paper): see docs/measurements/2026-12-performance-history.md
  race_first: 1          # repeats per duplet in the first racing slice; slices double
  race_z: 3.0
posteval:
  theta_n: 8
  trials_per_duplet: 10
  max_collisions: 1     # binary criterion: the first penalised collision fails the trial
  seed: 2002
noise:
  levels: [0.0, 0.001, 0.003, 0.01, 0.03, 0.05, 0.1, 0.3, 1.0, 1.5]
  trials: 64
  seed: 3003
phases:
  trials: 32
  seed: 4004
# the estimate's sample of raced selection (race_sample.nc; sbotlab estimate, book/performance.md):
# one chunk of this pool raced at the selection settings of the scale `of` names, a chunk of its size
# (test: its own settings; the paper's 36,000 trials per member would cost more than the rest of
# a test build's selection)
race_sample:
  of: test
pool_roles:
  top: 3            # best selection-pool members post-evaluated for their role ratios (sensitivity chapter)
run_findings:
  stride: 3
  trials_per_duplet: 2
  noise_levels: [0.0, 1.0]
  noise_trials: 8
  ra_trials: 8
  seed: 8008
role_map:
  distance_steps: 3
  offset_steps: 3
  noise_starts: 2
  noise_repeats: 2
  seed: 9009
snapshots:
  trials_per_duplet: 1
  seed: 5005
# Two tiny variants, so the test run builds the sensitivity chapter.
# One variant, with a world of its own and an evolution setting of its own, is enough to test the
# study's wiring (config/sensitivity.yaml holds the study's set).
variants:
  quantised:
    description: motor commands and camera readings quantised
    world: {motor_levels: 32, camera_levels: 50}
    evolution: {runs: 1}
# The robot-test protocol (Table 1 in simulation; chapter "Robot-test protocol").  The paper gives no
# calibration of the LED colours' effects, so the blue and red profiles are assumptions
# (book/reconstruction.md gives their reasons).
robot_tests:
  trials_per_duplet: 1   # per Theta_8 duplet and condition, and per sweep strength
  seed: 6006
  time_cap: 3000        # steps (10 min): a trial still running then is unresolved
  lost_steps: 300       # steps (60 s) out of camera range that fail a trial
  max_attempts: 8       # grip attempts classed per trial
  conditions:            # name: start distance (cm), perception profile, the Table 1 test it simulates
    sim-G25: {distance: 25, profile: nominal, table1: G25}
    sim-G30: {distance: 30, profile: nominal, table1: G30}
    sim-B30: {distance: 30, profile: blue, table1: B30}
    sim-R30: {distance: 30, profile: red, table1: R30}
    # G30 with the collision response of section 6.1's account: after a penalised collision the
    # robots are moved 6 cm apart instead of only reverting the step (book/reconstruction.md)
    sim-G30-apart: {distance: 30, profile: nominal, reposition_gap: 6}
  profiles:              # perturbations of the nominal sensors (sbotlab/stages/robot_tests.py)
    nominal: {}
    blue: {camera_distance_gain: 1.15, camera_range: 42, angle_noise_extra: 1.5, gs_miss_rate: 0.02}
    red: {camera_distance_gain: 0.9, angle_noise_extra: 3.0, gs_miss_rate: 0.1}
  sweep:                 # one profile from nominal (0) to three times its perturbations, at 30 cm
    profile: red
    strengths: [0, 0.5, 1, 1.5, 2, 3]
# Beyond two robots (section 7's open question; chapter "Beyond two robots"): the chosen controller
# cloned onto N robots on a ring, neighbours spacing cm apart, orientations from Theta_8, under the
# robot-test protocol's time cap (robot_tests.time_cap) and no collision limit.
scalability:
  n_robots: [2, 3]   # the baseline and one larger count: each count is a program of its own to compile
  trials: 8     # per number of robots (the engine pads batches to 64 rows anyway)
  spacing: [25.0, 30.0]  # cm between ring neighbours, one uniform draw per trial (section 5's start distances)
  seed: 7007
# The N-robot study's stage family at its smallest (numbers mean nothing here).
swarm_evolution:
  n_robots: [3]          # robot counts to evolve for, each into data/<scale>/swarm/n<N>/
  runs: 2
  generations: 4
  first_generation: 2   # the selection pool: each pooled run's best genotype every stride-th generation from here
  stride: 1
  repeats: 1            # selection trials per member: the N-robot evolution trial set (>= 40 trials) this many times
  seed: 1101
