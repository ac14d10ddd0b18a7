# For the paper's later phases without a cluster: the laptop scale's shape, about 8 hours on
# 2 cores from nothing. Deviations from the paper: the vectorized backend, [64, 64] networks,
# total_steps 5e6 -> 1e6 (20%), eval_every 1e5 -> 5e4 (20 evaluations, not 50).
scale: workstation
methods: [sac, cbf_filter, cbf_reward, cbf_decay]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
sac:
  net_arch: [64, 64]
train:
  backend: vectorized
  seeds_per_job: 10
  total_steps: 1000000
  eval_every: 50000
  checkpoint_every: 100000
evaluation:
  episodes: 15
values:
  grid: 20
  fractions: [0.2, 1.0]
