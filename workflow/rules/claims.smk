# The paper's findings judged by SPEC section 6's pre-stated rules, from stored tables only:
# `snakemake results/<scale>/base/tables/claims.md -c2` rebuilds the verdicts without retraining.


rule claims:
    input:
        unpack(lambda wc: claims_inputs(wc.variant)),
    output:
        csv=table("{variant}", "claims.csv"),
        md=report(table("{variant}", "claims.md"), caption="../report/claims.rst", category="Claims",
                  subcategory="{variant}"),
    log:
        log("{variant}", "claims"),
    benchmark:
        bench("{variant}", "claims")
    params:
        total_steps=lambda wc: VCFG[wc.variant].train.total_steps,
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
        unpack(lambda wc: claims_inputs(wc.variant)),
    output:
        table("{variant}", "claims_by_budget.csv"),
    log:
        log("{variant}", "claims_budget"),
    benchmark:
        bench("{variant}", "claims_budget")
    params:
        total_steps=lambda wc: VCFG[wc.variant].train.total_steps,
        steps=lambda wc: VCFG[wc.variant].snapshot_steps(),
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
        table(BASE, "claims_by_budget.csv"),
    output:
        pdf=figure("claims_budget"),
        png=report(figure("claims_budget", "png"), caption="../report/claims_budget.rst", category="Claims"),
    log:
        log(None, "figures/claims_budget"),
    benchmark:
        bench(None, "figures/claims_budget")
    params:
        scale=SCALE,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/fig_claims_budget.py"


rule claims_by_variant:
    input:
        [table(v, "claims.csv") for v in VARIANTS],
    output:
        report(scale_table("claims_by_variant.md"), caption="../report/claims_by_variant.rst", category="Claims"),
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
