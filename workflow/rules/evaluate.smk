# Per-run jobs downstream of training: evaluation, value maps, the trajectory runs. A variant
# that changes none of a job's sections reads the run it shares (trained()); a job finds its run
# folder beside the done.json it reads.


rule evaluate:
    input:
        lambda wc: trained(wc.variant, wc.method, wc.seed),
    output:
        eval_csv("{variant}", "{method}", "{seed}"),
    log:
        log("{variant}", "evaluate/{method}/seed{seed}"),
    benchmark:
        bench("{variant}", "evaluate/{method}/seed{seed}")
    params:
        cfg=lambda wc: decided(wc.variant, "evaluate"),
    threads: 1
    resources:
        mem_mb=1500,
        runtime=lambda wc: max(10, int(len(VCFG[wc.variant].snapshot_steps()) * 0.2)),
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/evaluate.py"


rule values:
    input:
        lambda wc: trained(wc.variant, wc.method, wc.seed),
    output:
        values_csv("{variant}", "{method}", "{seed}"),
    log:
        log("{variant}", "values/{method}/seed{seed}"),
    benchmark:
        bench("{variant}", "values/{method}/seed{seed}")
    params:
        cfg=lambda wc: decided(wc.variant, "values"),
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
        run=lambda wc: trained(wc.variant, wc.method, VCFG[wc.variant].trajectories.seed),
        policy=lambda wc: policy_file(owner("train", wc.variant), wc.method, VCFG[wc.variant].trajectories.seed),
    output:
        trajectory_csv("{variant}", "{mode}", "{method}"),
    log:
        log("{variant}", "trajectories/{mode}/{method}"),
    benchmark:
        bench("{variant}", "trajectories/{mode}/{method}")
    params:
        cfg=lambda wc: decided(wc.variant, "trajectories"),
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
        table(BASE, T.front_page),
    log:
        log(BASE, "front_page_table"),
    benchmark:
        bench(BASE, "front_page_table")
    params:
        cfg=decided(BASE, "front_page_table"),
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
        run_done("{variant}", "{method}", "{seed}"),
    output:
        npz=policy_file("{variant}", "{method}", "{seed}"),
        pt=policy_file("{variant}", "{method}", "{seed}", "pt"),
    log:
        log("{variant}", "export_policy/{method}/seed{seed}"),
    benchmark:
        bench("{variant}", "export_policy/{method}/seed{seed}")
    params:
        cfg=lambda wc: decided(wc.variant, "export"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/export_policy.py"
