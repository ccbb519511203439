$schema: "https://json-schema.org/draft/2020-12/schema"
description: sbotlab workflow configuration (a scale file merged with config/config.yaml)
type: object
additionalProperties: false
required: [scale, evolution, selection, race_sample, posteval, noise, phases, snapshots, pool_roles, run_findings, role_map, robot_tests, scalability, swarm_evolution]
$defs:
  seed: {type: integer, minimum: 0, maximum: 4294967295}
  theta_n: {type: integer, minimum: 1, maximum: 360}
  count: {type: integer, minimum: 1}
  length: {type: number, exclusiveMinimum: 0}
  angle: {type: number, exclusiveMinimum: 0, maximum: 3.141592653589793, description: "radians"}
  noise: {type: number, minimum: 0}
  levels: {type: integer, minimum: 0, description: "0: continuous; n > 0: rounded to n equal steps of [0, 1]"}
  world:
    type: object
    additionalProperties: false
    description: "sbotlab.engine.world.WorldParams fields (units as there: cm, s, radians); noise_scale and max_collisions are set by each stage"
    properties:
      radius: {$ref: "#/$defs/length"}
      wheel_base: {$ref: "#/$defs/length"}
      max_speed: {$ref: "#/$defs/length"}
      dt: {$ref: "#/$defs/length"}
      camera_range: {$ref: "#/$defs/length"}
      gs_range: {$ref: "#/$defs/length"}
      gs_half_angle: {$ref: "#/$defs/angle"}
      socket_gap: {$ref: "#/$defs/length"}
      impact_max: {$ref: "#/$defs/angle"}
      gripper_half_width: {$ref: "#/$defs/angle"}
      claw_length: {$ref: "#/$defs/length"}
      claw_base_angle: {$ref: "#/$defs/angle"}
      gripper_rate: {type: number, exclusiveMinimum: 0, maximum: 1}
      dist_noise: {$ref: "#/$defs/noise"}
      angle_noise: {$ref: "#/$defs/noise"}
      motor_noise: {$ref: "#/$defs/noise"}
      init_noise: {$ref: "#/$defs/noise"}
      max_steps: {$ref: "#/$defs/count"}
      motor_noise_relative: {type: boolean, description: "motor noise Z (1 + U[+-m]) instead of Z + U[+-m]"}
      motor_levels: {$ref: "#/$defs/levels"}
      camera_levels: {$ref: "#/$defs/levels"}
      camera_distance_gain: {type: number, exclusiveMinimum: 0}
      camera_distance_bias: {type: number}
      gs_miss_rate: {type: number, minimum: 0, maximum: 1}
properties:
  scale:
    type: string
    enum: [test, quick, paper]
    description: which config/scales/<scale>.yaml supplies the defaults
  chosen:
    type: string
    enum: [evolved, reference]
    description: "the controller the stages after selection analyse: evolved and selected here, or the committed reference build's"
  evolution:
    type: object
    additionalProperties: false
    required: [runs, generations, population, n_parents, copies, mutation_rate, mutation_sigma, theta_n, trials_per_duplet, noise_scale, checkpoint_every, batch_runs]
    properties:
      runs: {$ref: "#/$defs/count", description: "evolutionary runs, seeded 1..runs"}
      generations: {$ref: "#/$defs/count"}
      population: {$ref: "#/$defs/count"}
      n_parents: {$ref: "#/$defs/count"}
      copies: {$ref: "#/$defs/count"}
      mutation_rate: {type: number, minimum: 0, maximum: 1}
      mutation_sigma: {type: number, exclusiveMinimum: 0}
      theta_n: {$ref: "#/$defs/theta_n"}
      trials_per_duplet: {$ref: "#/$defs/count"}
      noise_scale: {type: number, minimum: 0}
      checkpoint_every: {$ref: "#/$defs/count"}
      batch_runs:
        type: boolean
        description: "evolve all runs in one job, their populations evaluated in one batch each generation (bitwise the same runs; the GPU path); false: one job per run"
  selection:
    type: object
    additionalProperties: false
    required: [first_generation, stride, theta_n, trials_per_duplet, chunks, seed, method, race_first, race_z]
    properties:
      method:
        type: string
        enum: [racing, exhaustive]
        description: "racing: drop members whose upper confidence bound falls below the best lower bound after each slice of trials; exhaustive: every member on every trial (the paper)"
      race_first: {$ref: "#/$defs/count", description: "racing: repeats per duplet in the first slice; slices then double"}
      race_z: {type: number, minimum: 0, description: "racing: confidence bounds are mean +- race_z standard errors"}
      first_generation: {type: integer, minimum: 0}
      stride: {$ref: "#/$defs/count"}
      theta_n: {$ref: "#/$defs/theta_n"}
      trials_per_duplet: {$ref: "#/$defs/count"}
      chunks: {$ref: "#/$defs/count"}
      seed: {$ref: "#/$defs/seed"}
  posteval:
    type: object
    additionalProperties: false
    required: [theta_n, trials_per_duplet, max_collisions, seed]
    properties:
      theta_n: {$ref: "#/$defs/theta_n"}
      trials_per_duplet: {$ref: "#/$defs/count"}
      max_collisions:
        $ref: "#/$defs/count"
        description: "a post-evaluation trial ends (failed) at this many penalised collisions; 1 = the paper's binary criterion"
      seed: {$ref: "#/$defs/seed"}
  noise:
    type: object
    additionalProperties: false
    required: [levels, trials, seed]
    properties:
      levels:
        type: array
        minItems: 2
        items: {type: number, minimum: 0}
      trials: {$ref: "#/$defs/count"}
      seed: {$ref: "#/$defs/seed"}
  phases:
    type: object
    additionalProperties: false
    required: [trials, seed]
    properties:
      trials: {type: integer, minimum: 2, description: "traced trials, half asymmetric and half symmetric"}
      seed: {$ref: "#/$defs/seed"}
  snapshots:
    type: object
    additionalProperties: false
    required: [trials_per_duplet, seed]
    properties:
      trials_per_duplet: {$ref: "#/$defs/count", description: "recorded trials per Theta_8 duplet to pick Fig. 3's trials from"}
      seed: {$ref: "#/$defs/seed"}
  race_sample:
    type: object
    additionalProperties: false
    required: [of]
    properties:
      of: {enum: [test, quick, paper], description: "the scale whose selection settings the race sample races (one chunk of that scale's size)"}
  pool_roles:
    type: object
    additionalProperties: false
    required: [top]
    properties:
      top: {$ref: "#/$defs/count", description: "best selection-pool members post-evaluated (on the post-evaluation's trials) for their role ratios"}
  run_findings:
    type: object
    additionalProperties: false
    required: [stride, trials_per_duplet, noise_levels, noise_trials, ra_trials, seed]
    properties:
      stride: {$ref: "#/$defs/count", description: "every stride-th generation of each run (and its last) is read"}
      trials_per_duplet: {$ref: "#/$defs/count", description: "post-evaluation trials per duplet of each controller"}
      noise_levels:
        type: array
        minItems: 2
        items: {type: number, minimum: 0}
        description: "noise factors of each controller's short noise sweep"
      noise_trials: {type: integer, minimum: 2, description: "trials per condition and level of the short noise sweep"}
      ra_trials: {type: integer, minimum: 2, description: "recorded trials per controller for the role-allocation phase"}
      seed: {$ref: "#/$defs/seed"}
  role_map:
    type: object
    additionalProperties: false
    required: [distance_steps, offset_steps, noise_starts, noise_repeats, seed]
    properties:
      distance_steps: {type: integer, minimum: 2, description: "start distances on the grid, 25 to 30 cm inclusive"}
      offset_steps: {$ref: "#/$defs/count", description: "orientation offsets of each robot, -5 to 5 degrees inclusive"}
      noise_starts: {$ref: "#/$defs/count", description: "fixed starts per duplet for the noise test"}
      noise_repeats: {$ref: "#/$defs/count", description: "noisy trials per fixed start"}
      seed: {$ref: "#/$defs/seed"}
  robot_tests:
    type: object
    additionalProperties: false
    required: [trials_per_duplet, seed, time_cap, lost_steps, max_attempts, conditions, profiles, sweep]
    properties:
      trials_per_duplet: {$ref: "#/$defs/count", description: "trials per Theta_8 duplet, per condition and per sweep strength"}
      seed: {$ref: "#/$defs/seed"}
      time_cap: {$ref: "#/$defs/count", description: "steps of 0.2 s; a trial still running then is unresolved"}
      lost_steps: {type: integer, minimum: 0, description: "steps out of camera range that fail a trial; 0: never"}
      max_attempts: {$ref: "#/$defs/count"}
      conditions:
        type: object
        minProperties: 1
        additionalProperties:
          type: object
          additionalProperties: false
          required: [distance, profile]
          properties:
            distance: {$ref: "#/$defs/length", description: "initial centre distance, cm"}
            profile: {type: string, description: "a key of robot_tests.profiles"}
            table1: {type: string, enum: [G25, G30, B30, R30], description: "the row of the paper's Table 1 this condition simulates"}
            reposition_gap: {type: number, minimum: 0, description: "cm; > 0: after a penalised collision the robots are moved apart to this gap"}
      profiles:
        type: object
        additionalProperties:
          type: [object, "null"]
          additionalProperties: false
          properties:
            camera_distance_gain: {type: number, exclusiveMinimum: 0}
            camera_distance_bias: {type: number, description: cm}
            camera_range: {$ref: "#/$defs/length"}
            angle_noise_extra: {type: number, minimum: 0, description: degree}
            gs_miss_rate: {type: number, minimum: 0, maximum: 1}
      sweep:
        type: object
        additionalProperties: false
        required: [profile, strengths]
        properties:
          profile: {type: string}
          strengths: {type: array, minItems: 2, items: {type: number, minimum: 0}}
  scalability:
    type: object
    additionalProperties: false
    required: [n_robots, trials, spacing, seed]
    properties:
      n_robots:
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: integer, minimum: 2, maximum: 12}
        description: "numbers of robots, each cloned the chosen controller; trials end at robot_tests.time_cap"
      trials: {$ref: "#/$defs/count", description: "trials per number of robots"}
      spacing:
        type: array
        minItems: 2
        maxItems: 2
        items: {type: number, minimum: 12}
        description: "[low, high] cm between ring neighbours' centres (uniform, one draw per trial); above a turret's diameter"
      seed: {$ref: "#/$defs/seed"}
  swarm_evolution:
    type: object
    additionalProperties: false
    required: [n_robots, runs, generations, first_generation, stride, repeats, seed]
    properties:
      n_robots:
        type: array
        uniqueItems: true
        items: {type: integer, minimum: 3, maximum: 6}
        description: "robot counts to evolve the controller for (each into data/<scale>/swarm/n<N>/); [] runs no study"
      runs: {$ref: "#/$defs/count", description: "evolutionary runs per robot count (seeds 1..runs)"}
      generations: {$ref: "#/$defs/count", description: "generations per run (the rest of the GA is section evolution's)"}
      first_generation: {type: integer, minimum: 0, description: "the selection pool starts at this generation"}
      stride: {$ref: "#/$defs/count", description: "every stride-th generation's best genotype is in the pool"}
      repeats: {$ref: "#/$defs/count", description: "selection trials: the N-robot evolution trial set this many times"}
      seed: {$ref: "#/$defs/seed"}
  variants:
    type: object
    description: "reconstruction variants (sbotlab/settings/variants.py): name -> overrides; run into data/<scale>/variants/<name>/"
    propertyNames: {pattern: "^[a-z][a-z0-9_]*$", not: {const: baseline}}
    additionalProperties:
      type: [object, "null"]
      additionalProperties: false
      properties:
        description: {type: string}
        world: {$ref: "#/$defs/world"}
        evolution: {type: object}
        selection: {type: object}
        posteval: {type: object}
        noise: {type: object}
        phases: {type: object}
        pool_roles: {type: object}
