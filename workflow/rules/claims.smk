# The paper's findings judged by SPEC section 6's pre-stated rules, from stored tables only:
# `snakemake results/<scale>/base/tables/claims.md -c2` rebuilds the verdicts without retraining.


rule claims:
    input:
        unpack(lambda wc: claims_inputs(wc.variant)),
    output:
        csv=table("{variant}", T.claims),
        md=report(table("{variant}", T.claims_md), caption="../report/claims.rst", category="Claims",
                  subcategory="{variant}"),
        seeds=table("{variant}", T.claims_seeds),
        samples=table("{variant}", T.claims_samples),
    log:
        log("{variant}", "claims"),
    benchmark:
        bench("{variant}", "claims")
    params:
        cfg=lambda wc: decided(wc.variant, "claims"),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=15,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/claims.py"


rule claims_along_run:
    input:
        episodes=lambda wc: claims_inputs(wc.variant)["episodes"],
    output:
        table("{variant}", T.claims_along_run),
    log:
        log("{variant}", "claims_along_run"),
    benchmark:
        bench("{variant}", "claims_along_run")
    params:
        cfg=lambda wc: decided(wc.variant, "claims_along_run"),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=15,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/claims_along_run.py"


# The budget sweep: variants that differ in T (train.total_steps), each trained to its own T.
rule budget_sweep_table:
    input:
        [table(v, T.claims) for v in BUDGETS],
    output:
        report(scale_table(T.budget_sweep), caption="../report/budget_sweep_table.rst", category="Claims"),
    log:
        log(None, "budget_sweep_table"),
    benchmark:
        bench(None, "budget_sweep_table")
    params:
        cfg={v: decided(v, "claims") for v in BUDGETS},
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/budget_sweep_table.py"


rule claims_by_variant:
    input:
        [table(v, T.claims) for v in VARIANTS],
    output:
        report(scale_table(T.claims_by_variant), caption="../report/claims_by_variant.rst", category="Claims"),
    log:
        log(None, "claims_by_variant"),
    benchmark:
        bench(None, "claims_by_variant")
    params:
        variants=VARIANTS,
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/claims_by_variant.py"


# Beside the verdicts: IQM, performance profiles, the seeds that learn, the variance split.
rule reporting:
    input:
        episodes=lambda wc: claims_inputs(wc.variant)["episodes"],
    output:
        csv=table("{variant}", T.reporting),
        md=report(table("{variant}", T.reporting_md), caption="../report/reporting.rst", category="Claims",
                  subcategory="{variant}"),
        profiles=table("{variant}", T.profiles),
    log:
        log("{variant}", "reporting"),
    benchmark:
        bench("{variant}", "reporting")
    params:
        cfg=lambda wc: decided(wc.variant, "reporting"),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=15,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/reporting.py"
