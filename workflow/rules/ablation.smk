# The ablation: for every config key that variants of the scale sweep one at a time, the
# final-window metrics and the QP's behaviour per method against the key's value.

job("ablation_table",
    input=[eval_csv(owner("evaluate", v), m, s) for v in SWEPT_VARIANTS for m in METHOD_NAMES for s in SEEDS],
    output={"csv": scale_table(T.ablation),
            "md": report(scale_table(T.ablation_md), caption="../report/ablation.rst", category="Ablation")},
    params={"sweeps": SWEEPS, "variants": SWEPT_VARIANTS,
            "cfg": {v: decided(v, "ablation_table") for v in SWEPT_VARIANTS}},
    mem_mb=2000, runtime=15)
