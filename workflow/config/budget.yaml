# The budget sweep for CBF Decay (issue 16): the two methods that F4 and F6 compare, trained at
# four lengths T, each run's beta schedule ending at its own T (a step of a longer run is not a
# shorter run: at 60k steps of a 120k run Decay's beta is still 0.5). The laptop scale's settings
# ([64, 64] networks, the vectorized backend, 10 seeds, 15 evaluation episodes, 10 evaluations
# per run, heatmaps at 20% and 100%); base is the laptop scale's T = 120,000 (README "Budget sweep"),
# on the vectorized backend: the laptop scale's when the sweep was run and published.
scale: budget
methods: [cbf_decay, cbf_filter]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
sac:
  net_arch: [64, 64]
train:
  backend: vectorized
  seeds_per_job: 10
  total_steps: 120000
  eval_every: 12000
  checkpoint_every: 24000
evaluation:
  episodes: 15
values:
  grid: 20
  fractions: [0.2, 1.0]
variants:
  t30k: {train: {total_steps: 30000, eval_every: 3000, checkpoint_every: 6000}}
  t60k: {train: {total_steps: 60000, eval_every: 6000, checkpoint_every: 12000}}
  t240k: {train: {total_steps: 240000, eval_every: 24000, checkpoint_every: 48000}}
  # The paper's first-phase budget (issue 29): evaluated at the paper's cadence (every 100,000
  # steps), a checkpoint at each of them (a checkpoint must fall on a snapshot step: about 15 min of
  # a job at ~1,100 seed-steps/s), on the jax backend with the kernels pinned (guardrl.kernels).
  t1m: {train: {backend: jax, total_steps: 1000000, eval_every: 100000, checkpoint_every: 100000}}
# The budget sweep's points, by variant (declared, never inferred): base trains 120,000 steps.
budgets: [t30k, t60k, base, t240k, t1m]
