rule train:
    output:
        f"{RES}/runs/{{method}}/seed{{seed}}/done.json",
    log:
        f"{RES}/logs/train/{{method}}/seed{{seed}}.log",
    benchmark:
        f"{RES}/benchmarks/train/{{method}}/seed{{seed}}.tsv",
    params:
        cfg=sections("env", "cbf", "sac", "train"),
        run_dir=run_dir,
    threads: 1
    resources:
        mem_mb=lambda wc, attempt: 2000 * attempt,
        runtime=lambda wc, attempt: max(30, int(CFG.train.total_steps / 40 / 60)) * attempt,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/train.py"
