# CI's scale: every rule, all four methods, 2 seeds, a thousand steps; minutes on 2 cores.
# Numbers are meaningless at this length: it checks that the DAG runs end to end, on the
# vectorized backend (one job per method trains both seeds; the default scale's jax backend
# would spend these minutes compiling, and its runs are tested in tests/). Episodes are
# cut at 200 steps (not 1000) so that a run meets several scenarios and, with them, the CBF
# zone; with one 1000-step episode of random actions the four methods never differ.
scale: smoke
methods: [sac, cbf_filter, cbf_reward, cbf_decay]
seeds: [0, 1]
env:
  max_steps: 200
sac:
  learning_starts: 100
train:
  backend: vectorized
  total_steps: 1000
  eval_every: 200
  checkpoint_every: 400
evaluation:
  episodes: 3
values:
  grid: 8
  fractions: [0.2, 1.0]
