# The default scale: the paper's DAG shape (4 methods x 10 seeds, the same env, CBF and 15
# evaluation episodes), scaled to fit about an hour on 2 cores from nothing.
# Deviations from the paper, and why (docs/scales.md):
#   - the jax backend (10 seeds of a method in one compiled program; the same SAC as SB3's, and
#     1.6x the torch vectorized backend here: docs/internals.md, "Training backends");
#   - [64, 64] networks instead of SB3's [256, 256]: ~7x the seed-steps per second here
#     (bench/training_throughput.py), and the task is learnable with them;
#   - total_steps 5e6 -> 1.2e5 (2.4%), eval_every 1e5 -> 1.2e4 (10 evaluations, not 50); heatmaps
#     at 20% and 100% of training as in the paper.
scale: laptop
methods: [sac, cbf_filter, cbf_reward, cbf_decay]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
sac:
  net_arch: [64, 64]
train:
  backend: jax
  seeds_per_job: 10
  total_steps: 120000
  eval_every: 12000
  checkpoint_every: 24000
evaluation:
  episodes: 15
values:
  grid: 20
  fractions: [0.2, 1.0]
