# Training. With a backend that trains one seed per process (sb3), one job per (variant, method, seed).
# With one that trains many (vectorized, jax), one job per variant, method and chunk of train.seeds_per_job seeds (one rule per chunk, so that each
# job's outputs are its seeds' done.json files); everything downstream depends on the per-seed
# done.json. Only the variants that change a training section train (owned("train")). A job's
# params are the sections that decide its numbers alone: its seeds and folders it reads from its
# outputs, so regrouping the seeds (train.seeds_per_job) or checkpointing more often reruns nothing.
# Training is the critical path: its jobs go first when cores free up (priority), so that the
# last method's training does not wait behind the first methods' evaluations.
if BACKEND.max_seeds == 1:
    job("train",
        output=[run_done("{variant}", "{method}", "{seed}")],
        at="{variant}", each="train/{method}/seed{seed}",
        params={"cfg": lambda wc: decided(wc.variant, "train")},
        threads=CFG.sac.torch_threads, priority=1,
        mem_mb=lambda wc, attempt: 2000 * attempt,
        runtime=lambda wc, attempt: train_runtime(wc.variant, 1) * attempt)
else:
    for chunk in SEED_CHUNKS:
        job(chunk_rule_name(chunk),
            output=[run_done("{variant}", "{method}", seed) for seed in chunk],
            at="{variant}", each=f"train/{{method}}/{chunk_label(chunk)}",
            params={"cfg": lambda wc: decided(wc.variant, "train")},
            threads=CFG.sac.torch_threads, priority=1,
            mem_mb=lambda wc, attempt, n=len(chunk): (1000 + 200 * n) * attempt,
            runtime=lambda wc, attempt, n=len(chunk): train_runtime(wc.variant, n) * attempt,
            script_name="train")
