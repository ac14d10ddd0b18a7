# One rule per figure of the paper, named after its LaTeX label; each only draws a table of the
# scale's base variant. The default scale's figures go to figures/, another's to figures/<scale>/.


rule fig_rew_ep_length:
    input:
        table(BASE, "eval_summary.csv"),
    output:
        pdf=figure("rew_ep_length"),
        png=report(figure("rew_ep_length", "png"), caption="../report/rew_ep_length.rst", category="Figures"),
    log:
        log(None, "figures/rew_ep_length"),
    benchmark:
        bench(None, "figures/rew_ep_length"),
    params:
        scale=SCALE,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/fig_rew_ep_length.py"


rule fig_value_func:
    input:
        [table(BASE, f"values_{m}.csv") for m in FIGURE_NEEDS["value_func"]],
    output:
        pdf=figure("value_func"),
        png=report(figure("value_func", "png"), caption="../report/value_func.rst", category="Figures"),
    log:
        log(None, "figures/value_func"),
    benchmark:
        bench(None, "figures/value_func"),
    params:
        scale=SCALE,
        panels=value_panels(False),
        cfg=decided(BASE, "figure_curves"),
        columns=3,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/fig_value_func.py"


rule fig_value_func_all:
    input:
        [table(BASE, f"values_{m}.csv") for m in METHOD_NAMES],
    output:
        pdf=figure("value_func_all"),
        png=report(figure("value_func_all", "png"), caption="../report/value_func_all.rst", category="Figures"),
    log:
        log(None, "figures/value_func_all"),
    benchmark:
        bench(None, "figures/value_func_all"),
    params:
        scale=SCALE,
        panels=value_panels(True),
        cfg=decided(BASE, "figure_curves"),
        columns=len(METHOD_NAMES),
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/fig_value_func.py"


rule fig_traj:
    input:
        table(BASE, "traj_without_cbf.csv"),
    output:
        pdf=figure("traj"),
        png=report(figure("traj", "png"), caption="../report/traj.rst", category="Figures"),
    log:
        log(None, "figures/traj"),
    benchmark:
        bench(None, "figures/traj"),
    params:
        scale=SCALE,
        cfg=decided(BASE, "figure_traj"),
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/fig_traj.py"


rule fig_traj_cbf:
    input:
        table(BASE, "traj_with_cbf.csv"),
    output:
        pdf=figure("traj_cbf"),
        png=report(figure("traj_cbf", "png"), caption="../report/traj_cbf.rst", category="Figures"),
    log:
        log(None, "figures/traj_cbf"),
    benchmark:
        bench(None, "figures/traj_cbf"),
    params:
        scale=SCALE,
        cfg=decided(BASE, "figure_traj"),
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/fig_traj.py"


rule fig_unicycle:
    output:
        pdf=figure("unicycle"),
        png=report(figure("unicycle", "png"), caption="../report/unicycle.rst", category="Figures"),
    log:
        log(None, "figures/unicycle"),
    benchmark:
        bench(None, "figures/unicycle"),
    params:
        scale=SCALE,
        cfg=decided(BASE, "figure_schematic"),
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/fig_unicycle.py"


rule fig_front_page:
    input:
        table(BASE, "front_page.csv"),
    output:
        pdf=figure("front_page"),
        png=report(figure("front_page", "png"), caption="../report/front_page.rst", category="Figures"),
    log:
        log(None, "figures/front_page"),
    benchmark:
        bench(None, "figures/front_page"),
    params:
        scale=SCALE,
        cfg=decided(BASE, "figure_schematic"),
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/fig_front_page.py"
