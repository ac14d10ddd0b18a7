# The CBF-constant ablation (issue 10): the shifted point's eps and the class-K gain gamma,
# which the paper does not give (SPEC section 2 takes 0.05 m and 1.0 /s), swept one at a time
# around those defaults. Each variant trains all four methods; results/ablation/<variant>/.
# Sized to run in about an hour on 2 cores: the laptop scale's settings ([64, 64] networks,
# the jax backend, kernels pinned) with 5 seeds instead of 10 and 40k steps instead of 120k, so that
# five variants cost what one laptop run does (docs/variants.md).
scale: ablation
methods: [sac, cbf_filter, cbf_reward, cbf_decay]
seeds: [0, 1, 2, 3, 4]
sac:
  net_arch: [64, 64]
train:
  backend: jax
  seeds_per_job: 5
  total_steps: 40000
  eval_every: 4000
  checkpoint_every: 8000
evaluation:
  episodes: 15
values:
  grid: 20
  fractions: [0.2, 1.0]
trajectories:
  seed: 0
variants:
  eps_0.1: {cbf: {eps: 0.1}}
  eps_0.2: {cbf: {eps: 0.2}}
  gamma_0.3: {cbf: {gamma: 0.3}}
  gamma_3.0: {cbf: {gamma: 3.0}}
# The sweeps the ablation draws: each key and the variants that set it alone (declared, never inferred).
sweeps:
  cbf.eps: [eps_0.1, eps_0.2]
  cbf.gamma: [gamma_0.3, gamma_3.0]
