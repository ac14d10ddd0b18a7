# One rule per figure of the paper, named after its LaTeX label; each only draws a table.


rule fig_rew_ep_length:
    input:
        f"{RES}/tables/eval_summary.csv",
    output:
        pdf="figures/rew_ep_length.pdf",
        png=report("figures/rew_ep_length.png", caption="../report/rew_ep_length.rst", category="Figures"),
    log:
        f"{RES}/logs/figures/rew_ep_length.log",
    benchmark:
        f"{RES}/benchmarks/figures/rew_ep_length.tsv",
    params:
        scale=SCALE,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/fig_rew_ep_length.py"


rule fig_value_func:
    input:
        expand(f"{RES}/tables/values_{{method}}.csv", method=["cbf_decay", "cbf_filter"]),
    output:
        pdf="figures/value_func.pdf",
        png=report("figures/value_func.png", caption="../report/value_func.rst", category="Figures"),
    log:
        f"{RES}/logs/figures/value_func.log",
    benchmark:
        f"{RES}/benchmarks/figures/value_func.tsv",
    params:
        scale=SCALE,
        panels=value_panels(False),
        cfg=sections("env", "train", "values"),
        columns=3,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/fig_value_func.py"


rule fig_value_func_all:
    input:
        expand(f"{RES}/tables/values_{{method}}.csv", method=METHOD_NAMES),
    output:
        pdf="figures/value_func_all.pdf",
        png=report("figures/value_func_all.png", caption="../report/value_func_all.rst", category="Figures"),
    log:
        f"{RES}/logs/figures/value_func_all.log",
    benchmark:
        f"{RES}/benchmarks/figures/value_func_all.tsv",
    params:
        scale=SCALE,
        panels=value_panels(True),
        cfg=sections("env", "train", "values"),
        columns=len(METHOD_NAMES),
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/fig_value_func.py"


rule fig_traj:
    input:
        f"{RES}/tables/traj_without_cbf.csv",
    output:
        pdf="figures/traj.pdf",
        png=report("figures/traj.png", caption="../report/traj.rst", category="Figures"),
    log:
        f"{RES}/logs/figures/traj.log",
    benchmark:
        f"{RES}/benchmarks/figures/traj.tsv",
    params:
        scale=SCALE,
        cfg=sections("env", "values"),
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/fig_traj.py"


rule fig_traj_cbf:
    input:
        f"{RES}/tables/traj_with_cbf.csv",
    output:
        pdf="figures/traj_cbf.pdf",
        png=report("figures/traj_cbf.png", caption="../report/traj_cbf.rst", category="Figures"),
    log:
        f"{RES}/logs/figures/traj_cbf.log",
    benchmark:
        f"{RES}/benchmarks/figures/traj_cbf.tsv",
    params:
        scale=SCALE,
        cfg=sections("env", "values"),
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/fig_traj.py"


rule fig_unicycle:
    output:
        pdf="figures/unicycle.pdf",
        png=report("figures/unicycle.png", caption="../report/unicycle.rst", category="Figures"),
    log:
        f"{RES}/logs/figures/unicycle.log",
    benchmark:
        f"{RES}/benchmarks/figures/unicycle.tsv",
    params:
        scale=SCALE,
        cfg=sections("env", "cbf"),
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/fig_unicycle.py"


rule fig_front_page:
    input:
        f"{RES}/tables/front_page.csv",
    output:
        pdf="figures/front_page.pdf",
        png=report("figures/front_page.png", caption="../report/front_page.rst", category="Figures"),
    log:
        f"{RES}/logs/figures/front_page.log",
    benchmark:
        f"{RES}/benchmarks/figures/front_page.tsv",
    params:
        scale=SCALE,
        cfg=sections("env", "cbf"),
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/fig_front_page.py"
