rule evaluate:
    input:
        f"{RES}/runs/{{method}}/seed{{seed}}/done.json",
    output:
        f"{RES}/eval/{{method}}/seed{{seed}}.csv",
    log:
        f"{RES}/logs/evaluate/{{method}}/seed{{seed}}.log",
    benchmark:
        f"{RES}/benchmarks/evaluate/{{method}}/seed{{seed}}.tsv",
    params:
        cfg=sections("env", "cbf", "train", "evaluation"),
        run_dir=run_dir,
    threads: 1
    resources:
        mem_mb=1500,
        runtime=lambda wc: max(10, int(len(CFG.snapshot_steps()) * 0.2)),
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/evaluate.py"


rule values:
    input:
        f"{RES}/runs/{{method}}/seed{{seed}}/done.json",
    output:
        f"{RES}/values/{{method}}/seed{{seed}}.csv",
    log:
        f"{RES}/logs/values/{{method}}/seed{{seed}}.log",
    benchmark:
        f"{RES}/benchmarks/values/{{method}}/seed{{seed}}.tsv",
    params:
        cfg=sections("env", "cbf", "train", "values"),
        run_dir=run_dir,
    threads: 1
    resources:
        mem_mb=1500,
        runtime=10,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/values.py"


rule trajectories:
    input:
        run=lambda wc: run_done(wc.method, CFG.trajectories.seed),
        policy=f"{RES}/policies/{{method}}.pt",
    output:
        f"{RES}/trajectories/{{mode}}/{{method}}.csv",
    log:
        f"{RES}/logs/trajectories/{{mode}}/{{method}}.log",
    benchmark:
        f"{RES}/benchmarks/trajectories/{{mode}}/{{method}}.tsv",
    params:
        cfg=sections("env", "cbf", "train", "values", "trajectories", "robot"),
        run_dir=lambda wc: f"{RES}/runs/{wc.method}/seed{CFG.trajectories.seed}",
    threads: 1
    resources:
        mem_mb=1500,
        runtime=10,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/trajectories.py"


rule front_page_table:
    output:
        f"{RES}/tables/front_page.csv",
    log:
        f"{RES}/logs/front_page_table.log",
    benchmark:
        f"{RES}/benchmarks/front_page_table.tsv",
    params:
        cfg=sections("env", "cbf", "values"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/front_page_table.py"


rule export_policy:
    input:
        lambda wc: run_done(wc.method, CFG.trajectories.seed),
    output:
        f"{RES}/policies/{{method}}.pt",
    log:
        f"{RES}/logs/export_policy/{{method}}.log",
    benchmark:
        f"{RES}/benchmarks/export_policy/{{method}}.tsv",
    params:
        snapshot=lambda wc: f"{RES}/runs/{wc.method}/seed{CFG.trajectories.seed}/snapshots/step_{CFG.train.total_steps:09d}.zip",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/export_policy.py"
