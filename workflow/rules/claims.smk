# The paper's findings judged by SPEC section 6's pre-stated rules, from stored tables only:
# `snakemake results/<scale>/tables/claims.md -c2` rebuilds the verdicts without retraining.


rule claims:
    input:
        **claims_inputs(),
    output:
        csv=f"{RES}/tables/claims.csv",
        md=report(f"{RES}/tables/claims.md", caption="../report/claims.rst", category="Claims"),
    log:
        f"{RES}/logs/claims.log",
    benchmark:
        f"{RES}/benchmarks/claims.tsv",
    params:
        total_steps=CFG.train.total_steps,
    threads: 1
    resources:
        mem_mb=2000,
        runtime=15,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/claims.py"


rule claims_budget:
    input:
        **claims_inputs(),
    output:
        f"{RES}/tables/claims_by_budget.csv",
    log:
        f"{RES}/logs/claims_budget.log",
    benchmark:
        f"{RES}/benchmarks/claims_budget.tsv",
    params:
        total_steps=CFG.train.total_steps,
        steps=CFG.snapshot_steps(),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/claims_budget.py"


rule fig_claims_budget:
    input:
        f"{RES}/tables/claims_by_budget.csv",
    output:
        pdf="figures/claims_budget.pdf",
        png=report("figures/claims_budget.png", caption="../report/claims_budget.rst", category="Claims"),
    log:
        f"{RES}/logs/figures/claims_budget.log",
    benchmark:
        f"{RES}/benchmarks/figures/claims_budget.tsv",
    params:
        scale=SCALE,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/fig_claims_budget.py"
