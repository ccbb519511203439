# sbotlab workflow configuration.
# `scale` picks one of config/scales/{test,quick,paper}.yaml; any key set here
# (or with `snakemake --config key=value`) overrides that scale's value.
scale: quick

# The robot-test protocol (Table 1 in simulation; book chapter "Robot-test
# protocol"), the same at every scale; trial counts and the rule's limits are
# in the scale files.  The paper gives no calibration of the LED colours'
# effects on the camera and the optical barrier, so the blue and red profiles
# are assumptions: book/reconstruction.md gives their reasons.
robot_tests:
  conditions:            # name: start distance (cm), perception profile, the Table 1 test it simulates
    sim-G25: {distance: 25, profile: nominal, table1: G25}
    sim-G30: {distance: 30, profile: nominal, table1: G30}
    sim-B30: {distance: 30, profile: blue, table1: B30}
    sim-R30: {distance: 30, profile: red, table1: R30}
    # G30 with the collision response of section 6.1's account: after a penalised collision the
    # robots are moved 6 cm apart instead of only reverting the step (book/reconstruction.md)
    sim-G30-apart: {distance: 30, profile: nominal, reposition_gap: 6}
  profiles:              # perturbations of the nominal sensors (sbotlab/analyses/robot_tests.py)
    nominal: {}
    blue: {camera_distance_gain: 1.15, camera_range: 42, angle_noise_extra: 1.5, gs_miss_rate: 0.02}
    red: {camera_distance_gain: 0.9, angle_noise_extra: 3.0, gs_miss_rate: 0.1}
  sweep:                 # one profile from nominal (0) to three times its perturbations, at 30 cm
    profile: red
    strengths: [0, 0.5, 1, 1.5, 2, 3]
