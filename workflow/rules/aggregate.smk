rule aggregate_eval:
    input:
        per_seed(f"{RES}/eval/{{method}}/seed{{seed}}.csv"),
    output:
        runs=f"{RES}/tables/eval_runs.csv",
        summary=f"{RES}/tables/eval_summary.csv",
        final=f"{RES}/tables/final_summary.csv",
        final_md=f"{RES}/tables/final_summary.md",
    log:
        f"{RES}/logs/aggregate_eval.log",
    benchmark:
        f"{RES}/benchmarks/aggregate_eval.tsv",
    threads: 1
    resources:
        mem_mb=2000,
        runtime=15,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/aggregate_eval.py"


rule aggregate_values:
    input:
        lambda wc: per_seed(f"{RES}/values/{{method}}/seed{{seed}}.csv", methods=[wc.method]),
    output:
        f"{RES}/tables/values_{{method}}.csv",
    log:
        f"{RES}/logs/aggregate_values/{{method}}.log",
    benchmark:
        f"{RES}/benchmarks/aggregate_values/{{method}}.tsv",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/aggregate_values.py"


rule trajectory_table:
    input:
        expand(f"{RES}/trajectories/{{{{mode}}}}/{{method}}.csv", method=METHOD_NAMES),
    output:
        f"{RES}/tables/traj_{{mode}}.csv",
    log:
        f"{RES}/logs/trajectory_table_{{mode}}.log",
    benchmark:
        f"{RES}/benchmarks/trajectory_table_{{mode}}.tsv",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/concat_tables.py"


rule sim2real_gap:
    input:
        expand(f"{RES}/tables/traj_{{mode}}.csv", mode=["without_cbf", "with_cbf"]),
    output:
        csv=f"{RES}/tables/sim2real_gap.csv",
        md=f"{RES}/tables/sim2real_gap.md",
    log:
        f"{RES}/logs/sim2real_gap.log",
    benchmark:
        f"{RES}/benchmarks/sim2real_gap.tsv",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/sim2real_gap.py"
