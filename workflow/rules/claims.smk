# The paper's findings judged by SPEC section 6's pre-stated rules, from stored tables only:
# `snakemake results/<scale>/base/tables/claims.md -c2` rebuilds the verdicts without retraining.

job("claims",
    input=[unpack(lambda wc: claims_inputs(wc.variant))],
    output={"csv": table("{variant}", T.claims),
            "md": report(table("{variant}", T.claims_md), caption="../report/claims.rst", category="Claims",
                         subcategory="{variant}"),
            "seeds": table("{variant}", T.claims_seeds),
            "samples": table("{variant}", T.claims_samples)},
    at="{variant}",
    params={"cfg": lambda wc: decided(wc.variant, "claims")},
    mem_mb=2000, runtime=15)

job("claims_along_run",
    input={"episodes": lambda wc: claims_inputs(wc.variant)["episodes"]},
    output=[table("{variant}", T.claims_along_run)],
    at="{variant}",
    params={"cfg": lambda wc: decided(wc.variant, "claims_along_run")},
    mem_mb=2000, runtime=15)

# The budget sweep: variants that differ in T (train.total_steps), each trained to its own T.
job("budget_sweep_table",
    input=[table(v, T.claims) for v in BUDGETS],
    output=[report(scale_table(T.budget_sweep), caption="../report/budget_sweep_table.rst", category="Claims")],
    params={"cfg": {v: decided(v, "budget_sweep_table") for v in BUDGETS}})

job("claims_by_variant",
    input=[table(v, T.claims) for v in VARIANTS],
    output=[report(scale_table(T.claims_by_variant), caption="../report/claims_by_variant.rst", category="Claims")],
    params={"variants": VARIANTS})

# Beside the verdicts: IQM, performance profiles, the seeds that learn, the variance split.
job("reporting",
    input={"episodes": lambda wc: claims_inputs(wc.variant)["episodes"]},
    output={"csv": table("{variant}", T.reporting),
            "md": report(table("{variant}", T.reporting_md), caption="../report/reporting.rst", category="Claims",
                         subcategory="{variant}"),
            "profiles": table("{variant}", T.profiles)},
    at="{variant}",
    params={"cfg": lambda wc: decided(wc.variant, "reporting")},
    mem_mb=2000, runtime=15)
