# The paper's numbers (sections 4-6).  `sbotlab estimate --scale paper` projects its wall time.
evolution:
  runs: 20               # seeds 1..20
  generations: 10000
  population: 100
  n_parents: 5
  copies: 20
  mutation_rate: 0.25
  mutation_sigma: 0.5
  theta_n: 4
  trials_per_duplet: 4   # 10 duplets x 4 = 40 trials
  noise_scale: 1.0
  checkpoint_every: 100
  batch_runs: false      # true: all runs in one job, evaluated together (same results; docs/reproducibility.md)
selection:
  first_generation: 5000
  stride: 1              # every generation of the second half, as in the paper
  theta_n: 8
  trials_per_duplet: 1000
  chunks: 20
  seed: 1001
  method: racing         # or exhaustive (the paper): see docs/measurements/2026-12-performance-history.md
  race_first: 50         # repeats per duplet in the first racing slice; slices double
  race_z: 3.0
posteval:
  theta_n: 8
  trials_per_duplet: 1000
  max_collisions: 1     # binary criterion: the first penalised collision fails the trial
  seed: 2002
noise:
  levels: [0.0, 0.001, 0.003, 0.01, 0.03, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5, 1.0, 1.5]
  trials: 1000
  seed: 3003
phases:
  trials: 1000
  seed: 4004
# the estimate's sample of raced selection (race_sample.nc; sbotlab estimate, book/performance.md):
# one chunk of this pool raced at the selection settings of the scale `of` names, a chunk of its size
race_sample:
  of: paper
pool_roles:
  top: 8            # best selection-pool members post-evaluated for their role ratios (sensitivity chapter)
# Every run's best genotype every 500 generations (chapter "What sets the role").
run_findings:
  stride: 500
  trials_per_duplet: 100
  noise_levels: [0.0, 0.01, 0.03, 0.1, 0.3, 1.0]
  noise_trials: 200
  ra_trials: 60
  seed: 8008
role_map:
  distance_steps: 51
  offset_steps: 11
  noise_starts: 10
  noise_repeats: 10
  seed: 9009
snapshots:
  trials_per_duplet: 4
  seed: 5005

# Reconstruction variants (book/sensitivity.md); none by default.  The study set:
#   snakemake --cores 2 --configfile config/sensitivity.yaml
variants: {}
# The robot-test protocol (Table 1 in simulation; chapter "Robot-test protocol").  The paper gives no
# calibration of the LED colours' effects, so the blue and red profiles are assumptions
# (book/reconstruction.md gives their reasons).
robot_tests:
  trials_per_duplet: 100   # per Theta_8 duplet and condition, and per sweep strength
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
  n_robots: [2, 3, 4, 6]
  trials: 1000  # per number of robots
  spacing: [25.0, 30.0]  # cm between ring neighbours, one uniform draw per trial (section 5's start distances)
  seed: 7007
# Evolving for N robots (chapter "Evolved for N robots"): off by default; config/swarm.yaml turns it on.
swarm_evolution:
  n_robots: []          # robot counts to evolve for, each into data/<scale>/swarm/n<N>/
  runs: 20
  generations: 10000
  first_generation: 5000   # the selection pool: each pooled run's best genotype every stride-th generation from here
  stride: 10
  repeats: 25            # selection trials per member: the N-robot evolution trial set (>= 40 trials) this many times
  seed: 1101
