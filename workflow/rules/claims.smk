# The paper's findings judged by SPEC section 6's pre-stated rules, from stored tables only:
# `snakemake results/<scale>/base/tables/claims.md -c2` rebuilds the verdicts without retraining.


rule claims:
    input:
        unpack(lambda wc: claims_inputs(wc.variant)),
    output:
        csv=table("{variant}", "claims.csv"),
        md=report(table("{variant}", "claims.md"), caption="../report/claims.rst", category="Claims",
                  subcategory="{variant}"),
        seeds=table("{variant}", "claims_seeds.csv"),
        samples=table("{variant}", "claims_samples.npz"),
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


rule claims_along_run:
    input:
        episodes=lambda wc: claims_inputs(wc.variant)["episodes"],
    output:
        table("{variant}", "claims_along_run.csv"),
    log:
        log("{variant}", "claims_along_run"),
    benchmark:
        bench("{variant}", "claims_along_run")
    params:
        total_steps=lambda wc: VCFG[wc.variant].train.total_steps,
        steps=lambda wc: VCFG[wc.variant].snapshot_steps(),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=15,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/claims_along_run.py"


rule fig_claims_along_run:
    input:
        table(BASE, "claims_along_run.csv"),
    output:
        pdf=figure("claims_along_run"),
        png=report(figure("claims_along_run", "png"), caption="../report/figure.rst", category="Claims"),
    log:
        log(None, "figures/claims_along_run"),
    benchmark:
        bench(None, "figures/claims_along_run")
    params:
        plot="claims_along_run",
        caption="Verdicts along one run of length T: each finding's verdict at each evaluation step of the run, as if its evaluations had stopped there (the final window moving with the step). Only the rules whose meaning does not depend on T (SAC, CBF Filter, CBF Reward: F1-F3); CBF Decay's rules are left out because its beta falls to 0 at T, so a step of a longer run is not a shorter run (the budget sweep, ``--config scale=budget``, trains each T).",
        scale=SCALE,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/figure.py"


rule fig_claims_seeds:
    input:
        seeds=table(BASE, "claims_seeds.csv"),
        claims=table(BASE, "claims.csv"),
    output:
        pdf=figure("claims_seeds"),
        png=report(figure("claims_seeds", "png"), caption="../report/figure.rst", category="Claims"),
    log:
        log(None, "figures/claims_seeds"),
    benchmark:
        bench(None, "figures/claims_seeds")
    params:
        plot="claims_seeds",
        caption="The seeds behind each verdict: every rule's per-seed values (points; F8: each start's sim/real agreement, F6a: each Decay seed's early map against Filter's seed-averaged map), their mean (bar) and the rule's threshold (dashed). A mean and its interval hide what this shows: a skewed share (F5), returns capped at the goal's reward (F2a), one or two outlying seeds.",
        scale=SCALE,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/figure.py"


# The budget sweep: variants that differ in T (train.total_steps), each trained to its own T.
rule budget_sweep_table:
    input:
        [table(v, "claims.csv") for v in BUDGETS],
    output:
        report(scale_table("budget_sweep.csv"), caption="../report/budget_sweep_table.rst", category="Claims"),
    log:
        log(None, "budget_sweep_table"),
    benchmark:
        bench(None, "budget_sweep_table")
    params:
        budgets=BUDGETS,
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/budget_sweep_table.py"


rule fig_budget_sweep:
    input:
        scale_table("budget_sweep.csv"),
    output:
        pdf=figure("budget_sweep"),
        png=report(figure("budget_sweep", "png"), caption="../report/figure.rst", category="Claims"),
    log:
        log(None, "figures/budget_sweep"),
    benchmark:
        bench(None, "figures/budget_sweep")
    params:
        plot="budget_sweep",
        caption="The budget sweep: CBF Decay's findings (F4a-d, F5, F7) against the training length T, each point a set of runs trained to its own T (Decay's beta reaching 0 at T), with its bootstrap 95% interval, the threshold dashed and the verdict's colour.",
        scale=SCALE,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/figure.py"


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
