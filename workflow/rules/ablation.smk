# The ablation: for every config key that variants of the scale sweep one at a time, the
# final-window metrics and the QP's behaviour per method against the key's value.


rule ablation_table:
    input:
        [eval_csv(owner("evaluate", v), m, s) for v in SWEPT_VARIANTS for m in METHOD_NAMES for s in SEEDS],
    output:
        csv=scale_table("ablation.csv"),
        md=report(scale_table("ablation.md"), caption="../report/ablation.rst", category="Ablation"),
    log:
        log(None, "ablation_table"),
    benchmark:
        bench(None, "ablation_table")
    params:
        sweeps=SWEEPS,
        variants=SWEPT_VARIANTS,
        total_steps={v: VCFG[v].train.total_steps for v in SWEPT_VARIANTS},
    threads: 1
    resources:
        mem_mb=2000,
        runtime=15,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/ablation_table.py"


rule fig_ablation:
    input:
        scale_table("ablation.csv"),
    output:
        pdf=figure("ablation_{key}"),
        png=report(figure("ablation_{key}", "png"), caption="../report/figure.rst", category="Ablation"),
    log:
        log(None, "figures/ablation_{key}"),
    benchmark:
        bench(None, "figures/ablation_{key}")
    params:
        plot="ablation",
        caption="One config key swept one value at a time around the scale's base (dotted line). Per method, the seed mean and bootstrap 95% interval over the final window (the last 20% of training) of: the return w/ and w/o CBF, the share of steps taken in the CBF zone w/ and w/o CBF, the applied v / v_des in the zone w/ CBF (1: the QP never brakes), and the share of the constraint's correction carried by steering rather than braking.",
        scale=SCALE,
        base_value=lambda wc: SWEEPS[wc.key][BASE],
    wildcard_constraints:
        key="|".join(re.escape(k) for k in SWEEPS) or "no-sweep",
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/figure.py"
