# The default scale: the paper's DAG shape (4 methods x 10 seeds, SAC defaults, the same env,
# CBF and 15 evaluation episodes), with training scaled to fit about an hour on 2 cores.
# Sized from bench/throughput.py (~75 training steps/s per run, ~3 s per evaluated snapshot):
# 40 runs x 10,000 steps / 75 steps/s / 2 cores = ~45 min of training, plus ~10 min evaluation.
# Kept: everything but the length. Scaled: total_steps 5e6 -> 1e4 (0.2%), eval_every
# 1e5 -> 1e3 (10 evaluations, not 50), heatmaps at 20% and 100% of training as in the paper.
scale: laptop
methods: [sac, cbf_filter, cbf_reward, cbf_decay]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
train:
  total_steps: 10000
  eval_every: 1000
  checkpoint_every: 2000
evaluation:
  episodes: 15
values:
  grid: 20
  fractions: [0.2, 1.0]
