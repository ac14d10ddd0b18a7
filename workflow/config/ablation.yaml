# The CBF-constant ablation (issue 10): the shifted point's eps and the class-K gain gamma,
# which the paper does not give (SPEC section 2 takes 0.05 m and 1.0 /s), swept one at a time
# around those defaults. Each variant trains all four methods; results/ablation/<variant>/.
# Sized to run in about an hour on 2 cores: the laptop scale's settings ([64, 64] networks,
# the jax backend, kernels pinned) with 5 seeds instead of 10 and 40k steps instead of 120k, so that
# five variants cost what one laptop run does (docs/variants.md).
# It extends the laptop scale: only what differs is here.
extends: laptop
scale: ablation
seeds: [0, 1, 2, 3, 4]
train:
  seeds_per_job: 5
  total_steps: 40000
  eval_every: 4000
  checkpoint_every: 8000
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
