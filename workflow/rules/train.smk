# Training. With train.backend "sb3", one job per (method, seed). With "vectorized", one job per
# method and chunk of train.seeds_per_job seeds (one rule per chunk, so that each job's outputs
# are its seeds' done.json files); everything downstream depends on the per-seed done.json.
if CFG.train.backend == "sb3":

    rule train:
        output:
            run_done("{method}", "{seed}"),
        log:
            f"{RES}/logs/train/{{method}}/seed{{seed}}.log",
        benchmark:
            f"{RES}/benchmarks/train/{{method}}/seed{{seed}}.tsv",
        params:
            cfg=sections("env", "cbf", "sac", "train"),
            run_dirs=lambda wc: [run_dir(wc)],
            seeds=lambda wc: [int(wc.seed)],
        threads: CFG.sac.torch_threads
        resources:
            mem_mb=lambda wc, attempt: 2000 * attempt,
            runtime=lambda wc, attempt: train_runtime(1) * attempt,
        conda:
            "../envs/guardrl.yaml"
        script:
            "../scripts/train.py"

else:
    for chunk in SEED_CHUNKS:

        rule:
            name:
                chunk_rule_name(chunk)
            output:
                [run_done("{method}", seed) for seed in chunk],
            log:
                f"{RES}/logs/train/{{method}}/{chunk_label(chunk)}.log",
            benchmark:
                f"{RES}/benchmarks/train/{{method}}/{chunk_label(chunk)}.tsv",
            params:
                cfg=sections("env", "cbf", "sac", "train"),
                run_dirs=lambda wc, chunk=chunk: [f"{RES}/runs/{wc.method}/seed{s}" for s in chunk],
                seeds=list(chunk),
            threads: CFG.sac.torch_threads
            resources:
                mem_mb=lambda wc, attempt, chunk=chunk: (1000 + 200 * len(chunk)) * attempt,
                runtime=lambda wc, attempt, chunk=chunk: train_runtime(len(chunk)) * attempt,
            conda:
                "../envs/guardrl.yaml"
            script:
                "../scripts/train.py"
