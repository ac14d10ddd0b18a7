# Per-run jobs downstream of training: evaluation, value maps, the trajectory runs, the exported
# policy. A variant that changes none of a job's sections reads the run it shares (trained()); a
# job finds its run folder beside the done.json it reads. Each rule is its stage (guardrl.stages),
# its script (workflow/scripts/<name>.py) and its params: the sections that decide it.

job("evaluate",
    input=[lambda wc: trained(wc.variant, wc.method, wc.seed)],
    output=[eval_csv("{variant}", "{method}", "{seed}")],
    at="{variant}", each="evaluate/{method}/seed{seed}",
    params={"cfg": lambda wc: decided(wc.variant, "evaluate")},
    mem_mb=1500, runtime=lambda wc: max(10, int(len(VCFG[wc.variant].snapshot_steps()) * 0.2)))

job("values",
    input=[lambda wc: trained(wc.variant, wc.method, wc.seed)],
    output=[values_csv("{variant}", "{method}", "{seed}")],
    at="{variant}", each="values/{method}/seed{seed}",
    params={"cfg": lambda wc: decided(wc.variant, "values")},
    mem_mb=1500, runtime=10)

job("trajectories",
    input={"run": lambda wc: trained(wc.variant, wc.method, VCFG[wc.variant].trajectories.seed),
           "policy": lambda wc: policy_file(owner("train", wc.variant), wc.method, VCFG[wc.variant].trajectories.seed)},
    output=[trajectory_csv("{variant}", "{mode}", "{method}")],
    at="{variant}", each="trajectories/{mode}/{method}",
    params={"cfg": lambda wc: decided(wc.variant, "trajectories")},
    mem_mb=1500, runtime=10)

job("front_page_table",
    output=[table(BASE, T.front_page)],
    at=BASE,
    params={"cfg": decided(BASE, "front_page_table")})

job("export",
    input=[run_done("{variant}", "{method}", "{seed}")],
    output={"npz": policy_file("{variant}", "{method}", "{seed}"),
            "pt": policy_file("{variant}", "{method}", "{seed}", "pt")},
    at="{variant}", each="export/{method}/seed{seed}",
    params={"cfg": lambda wc: decided(wc.variant, "export")})
