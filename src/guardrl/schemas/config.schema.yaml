$schema: "https://json-schema.org/draft/2020-12/schema"
title: guardrl configuration
description: >
  One scale of the pipeline (workflow/config/<scale>.yaml) or one training run. Every section is
  optional; what is left out takes the defaults of guardrl.config's dataclasses (SPEC's numbers).
type: object
additionalProperties: false
$defs:
  positive: {type: number, exclusiveMinimum: 0}
  step_count: {type: integer, minimum: 1}
  # numpy's and torch's seeding take 32-bit seeds
  seed: {type: integer, minimum: 0, maximum: 4294967295}
  point: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
  # The names of guardrl.methods.REGISTRY; guardrl.config_loader.schema() adds them as an enum.
  method: {type: string, description: "a method of guardrl.methods.REGISTRY"}
properties:
  scale: {type: string, pattern: "^[a-z][a-z0-9_-]*$", description: "name of the scale; results go to results/<scale>/"}
  methods: {type: array, items: {$ref: "#/$defs/method"}, minItems: 1, uniqueItems: true}
  seeds: {type: array, items: {$ref: "#/$defs/seed"}, minItems: 1, uniqueItems: true}
  # The names of guardrl.plants.PLANTS; guardrl.config_loader.schema() adds them as an enum.
  plant: {type: string, description: "the sim2real runs' plant, a name of guardrl.plants.PLANTS"}
  plant_params:
    type: object
    description: >
      Parameters of a plant other than the skid-steer (whose are under robot), checked against
      the plant's registry row (guardrl.plants.PlantSpec.params).
  variants:
    type: object
    description: >
      Named partial configs (an ablation), each merged over the scale's own config; each lives
      under results/<scale>/<name>/. A variant may not set scale, methods, seeds, variants, sweeps or budgets.
    propertyNames: {pattern: "^[a-z][a-z0-9_-]*([.][a-z0-9][a-z0-9_-]*)*$"}
    additionalProperties: {$ref: "#"}
  sweeps:
    type: object
    description: >
      The ablation's sweeps: per config key ("cbf.eps"), the variants that each set that key alone
      to another number (the scale's base is every sweep's base point). Declared, never inferred.
    propertyNames: {pattern: "^[a-z_]+[.][a-z_]+$"}
    additionalProperties: {type: array, items: {type: string}, minItems: 1, uniqueItems: true}
  budgets:
    type: array
    description: >
      The budget sweep: variants ("base" among them, if it is a point) that train to different
      lengths (train.total_steps), each with its schedules ending at its own length.
    items: {type: string}
    minItems: 2
    uniqueItems: true
  env:
    type: object
    additionalProperties: false
    properties:
      arena_half_size: {$ref: "#/$defs/positive"}
      agent_radius: {$ref: "#/$defs/positive"}
      obstacle_radius: {$ref: "#/$defs/positive"}
      goal_radius: {$ref: "#/$defs/positive"}
      dt: {$ref: "#/$defs/positive"}
      goal_reward: {type: number}
      collision_reward: {type: number}
      max_steps: {$ref: "#/$defs/step_count"}
      v_des: {$ref: "#/$defs/positive"}
      omega_max: {$ref: "#/$defs/positive"}
      v_min: {type: number, minimum: 0}
  cbf:
    type: object
    additionalProperties: false
    properties:
      delta: {$ref: "#/$defs/positive"}
      eps: {$ref: "#/$defs/positive"}
      gamma: {$ref: "#/$defs/positive"}
      kappa: {$ref: "#/$defs/positive"}
  sac:
    type: object
    additionalProperties: false
    properties:
      learning_rate: {$ref: "#/$defs/positive"}
      buffer_size: {$ref: "#/$defs/step_count"}
      learning_starts: {type: integer, minimum: 0}
      batch_size: {$ref: "#/$defs/step_count"}
      tau: {type: number, exclusiveMinimum: 0, maximum: 1}
      gamma: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      train_freq: {$ref: "#/$defs/step_count"}
      gradient_steps: {$ref: "#/$defs/step_count"}
      ent_coef: {oneOf: [{const: auto}, {$ref: "#/$defs/positive"}]}
      net_arch: {type: array, items: {$ref: "#/$defs/step_count"}, minItems: 1}
      torch_threads: {$ref: "#/$defs/step_count"}
  train:
    type: object
    additionalProperties: false
    properties:
      total_steps: {$ref: "#/$defs/step_count"}
      eval_every: {$ref: "#/$defs/step_count"}
      checkpoint_every: {$ref: "#/$defs/step_count"}
      # The names of guardrl.backends.BACKENDS; guardrl.config_loader.schema() adds them as an enum.
      backend: {type: string, description: "a backend of guardrl.backends.BACKENDS (sb3: one seed per job; vectorized, jax: seeds_per_job seeds per job)"}
      seeds_per_job: {$ref: "#/$defs/step_count"}
      seed_axis: {enum: [map, vmap], description: "jax on CPU: the seeds as a loop (map) or one vmap-ped program"}
      device: {type: string, pattern: "^(cpu|cuda(:[0-9]+)?|mps)$"}
  evaluation:
    type: object
    additionalProperties: false
    properties:
      episodes: {$ref: "#/$defs/step_count"}
      scenario_seed: {$ref: "#/$defs/seed"}
  values:
    type: object
    additionalProperties: false
    properties:
      grid: {type: integer, minimum: 2}
      goal: {$ref: "#/$defs/point"}
      obstacle: {$ref: "#/$defs/point"}
      fractions: {type: array, items: {type: number, exclusiveMinimum: 0, maximum: 1}, minItems: 1, uniqueItems: true}
  trajectories:
    type: object
    additionalProperties: false
    properties:
      seed: {$ref: "#/$defs/seed"}
      starts: {type: integer, minimum: 1}
      radius: {$ref: "#/$defs/positive"}
      arc_deg: {type: number, exclusiveMinimum: 0, maximum: 360}
  robot:
    type: object
    additionalProperties: false
    description: the skid-steer plant of the "real" runs (guardrl.robots.skid_steer)
    properties:
      track: {$ref: "#/$defs/positive"}
      wheelbase: {$ref: "#/$defs/positive"}
      max_wheel_speed: {$ref: "#/$defs/positive"}
      motor_tau: {type: number, minimum: 0}
      icr_expansion: {type: number, minimum: 1}
      icr_x: {type: number}
      latency_steps: {type: integer, minimum: 0}
      pose_noise_xy: {type: number, minimum: 0}
      pose_noise_theta: {type: number, minimum: 0}
      control_dt: {$ref: "#/$defs/positive"}
      internal_dt: {$ref: "#/$defs/positive"}
