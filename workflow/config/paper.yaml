# The paper's protocol (SPEC section 4): 4 methods x 10 seeds x 5e6 steps, evaluated every
# 100k steps on 15 episodes, heatmaps at 1e6 and 5e6 steps. Everything not set here takes
# guardrl.config's defaults, which are the paper's numbers.
# Measured on a 2-core machine: ~75 training steps/s per run, so ~18.5 h per run: use SLURM.
scale: paper
methods: [sac, cbf_filter, cbf_reward, cbf_decay]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
train:
  total_steps: 5000000
  eval_every: 100000
  checkpoint_every: 100000
evaluation:
  episodes: 15
values:
  grid: 20
  fractions: [0.2, 1.0]
