# The budget sweep for CBF Decay (issue 16): the two methods that F4 and F6 compare, trained at
# six lengths T, each run's beta schedule ending at its own T (a step of a longer run is not a
# shorter run: at 60k steps of a 120k run Decay's beta is still 0.5). The laptop scale's settings
# ([64, 64] networks, the jax backend, 10 seeds, 15 evaluation episodes, 10 evaluations per run,
# heatmaps at 20% and 100%): it extends the laptop scale, so base trains what laptop does, T = 120,000
# (docs/results/budget.md). Every T trains on jax with the kernels pinned (the vectorized backend
# pays 38% for the pin, docs/reproducibility.md).
extends: laptop
scale: budget
methods: [cbf_decay, cbf_filter]
variants:
  t30k: {train: {total_steps: 30000, eval_every: 3000, checkpoint_every: 6000}}
  t60k: {train: {total_steps: 60000, eval_every: 6000, checkpoint_every: 12000}}
  t240k: {train: {total_steps: 240000, eval_every: 24000, checkpoint_every: 48000}}
  # The paper's first-phase budget (issue 29): evaluated at the paper's cadence (every 100,000
  # steps), a checkpoint at each of them (a checkpoint must fall on a snapshot step: about 15 min of
  # a job at ~1,100 seed-steps/s).
  t1m: {train: {total_steps: 1000000, eval_every: 100000, checkpoint_every: 100000}}
  # The paper's own budget (issue 42): T = 5e6 as the paper trains every method, at the paper's
  # cadence, a resume checkpoint at each evaluation; the value maps at 20% (1e6, Decay's first
  # phase) and 100% (Figure 3's pair). About 7 h of both cores per method at ~1,000 seed-steps/s per job.
  t5m: {train: {total_steps: 5000000, eval_every: 100000, checkpoint_every: 100000}}
# The budget sweep's points, by variant (declared, never inferred): base trains 120,000 steps.
budgets: [t30k, t60k, base, t240k, t1m, t5m]
