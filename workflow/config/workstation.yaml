# For the paper's later phases without a cluster: the laptop scale's shape, sized to run from
# nothing in about 2 h 15 min on 2 cores here (issue 17): at the jax backend's pipeline rate
# (about 920 seed-steps/s per training job, two at a time; docs/scales.md) 40 runs of 280,000
# steps train in about 1 h 40 min, and their 20 evaluations each take about 35 min more.
# Deviations from the paper: the jax backend, [64, 64] networks, total_steps 5e6 -> 2.8e5 (5.6%),
# eval_every 1e5 -> 1.4e4 (20 evaluations, not 50).
# It extends the laptop scale: only what differs is here.
extends: laptop
scale: workstation
train:
  total_steps: 280000
  eval_every: 14000
  checkpoint_every: 28000
