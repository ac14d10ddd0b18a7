# Tables of one variant, over its methods and seeds (from the evaluations it owns or shares).


rule aggregate_eval:
    input:
        lambda wc: per_seed(lambda m, s: eval_csv(owner("evaluate", wc.variant), m, s)),
    output:
        runs=table("{variant}", T.eval_runs),
        summary=table("{variant}", T.eval_summary),
        final=table("{variant}", T.final_summary),
        final_md=table("{variant}", T.final_summary_md),
    log:
        log("{variant}", "aggregate_eval"),
    benchmark:
        bench("{variant}", "aggregate_eval")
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
        lambda wc: per_seed(lambda m, s: values_csv(owner("values", wc.variant), m, s), methods=[wc.method]),
    output:
        table("{variant}", T.values),
    log:
        log("{variant}", "aggregate_values/{method}"),
    benchmark:
        bench("{variant}", "aggregate_values/{method}")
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
        lambda wc: [trajectory_csv(owner("trajectories", wc.variant), wc.mode, m) for m in METHOD_NAMES],
    output:
        table("{variant}", T.traj),
    log:
        log("{variant}", "trajectory_table_{mode}"),
    benchmark:
        bench("{variant}", "trajectory_table_{mode}")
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
        table("{variant}", T.traj_without_cbf),
        table("{variant}", T.traj_with_cbf),
    output:
        csv=table("{variant}", T.sim2real_gap),
        md=table("{variant}", T.sim2real_gap_md),
    log:
        log("{variant}", "sim2real_gap"),
    benchmark:
        bench("{variant}", "sim2real_gap")
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/sim2real_gap.py"
