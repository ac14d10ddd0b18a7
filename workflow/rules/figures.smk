# One rule per figure of the paper, named after its LaTeX label; each only draws a table of the
# scale's base variant. The default scale's figures go to figures/, another's to figures/<scale>/.


rule fig_rew_ep_length:
    input:
        table(BASE, "eval_summary.csv"),
    output:
        pdf=figure("rew_ep_length"),
        png=report(figure("rew_ep_length", "png"), caption="../report/figure.rst", category="Figures"),
    log:
        log(None, "figures/rew_ep_length"),
    benchmark:
        bench(None, "figures/rew_ep_length"),
    params:
        plot="rew_ep_length",
        caption='Average reward per episode with the CBF filter at deployment (left), without it (middle), and the share of steps spent in the CBF zone during the w/ CBF evaluations (right), against training steps. Lines: mean over seeds; bands: bootstrap 95% confidence interval over seeds (scipy.stats.bootstrap, percentile).',
        scale=SCALE,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/figure.py"


rule fig_value_func:
    input:
        [table(BASE, f"values_{m}.csv") for m in FIGURE_NEEDS["value_func"]],
    output:
        pdf=figure("value_func"),
        png=report(figure("value_func", "png"), caption="../report/figure.rst", category="Figures"),
    log:
        log(None, "figures/value_func"),
    benchmark:
        bench(None, "figures/value_func"),
    params:
        plot="value_func",
        caption='Critic value min(Q1, Q2)(s, mu(s)) at the centroids of a grid over the arena, agent facing the obstacle (red circle), fixed goal (green), averaged over seeds: CBF Decay at 20% of training, CBF Filter at 100%, CBF Decay at 100%. One colour scale for all panels.',
        scale=SCALE,
        panels=value_panels(False),
        cfg=decided(BASE, "figure_curves"),
        columns=3,
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/figure.py"


rule fig_value_func_all:
    input:
        [table(BASE, f"values_{m}.csv") for m in METHOD_NAMES],
    output:
        pdf=figure("value_func_all"),
        png=report(figure("value_func_all", "png"), caption="../report/figure.rst", category="Figures"),
    log:
        log(None, "figures/value_func_all"),
    benchmark:
        bench(None, "figures/value_func_all"),
    params:
        plot="value_func",
        caption='Seed-averaged critic value heatmaps of every method at both heatmap checkpoints (20% and 100% of training), one colour scale.',
        scale=SCALE,
        panels=value_panels(True),
        cfg=decided(BASE, "figure_curves"),
        columns=len(METHOD_NAMES),
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/figure.py"


rule fig_traj:
    input:
        table(BASE, "traj_without_cbf.csv"),
    output:
        pdf=figure("traj"),
        png=report(figure("traj", "png"), caption="../report/figure.rst", category="Figures"),
    log:
        log(None, "figures/traj"),
    benchmark:
        bench(None, "figures/traj"),
    params:
        plot="traj",
        caption='Trajectories of one trained policy per method (seed from the config), without CBF, from starts facing the obstacle: simulated on the unicycle (dotted, stop at max steps) and "real" on the four-wheel skid-steer plant (solid, stop on leaving the arena). Red: hit the obstacle; green: reached the goal; orange: left the arena or ran out of steps. Dashed purple: the collision circle.',
        scale=SCALE,
        cfg=decided(BASE, "figure_traj"),
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/figure.py"


rule fig_traj_cbf:
    input:
        table(BASE, "traj_with_cbf.csv"),
    output:
        pdf=figure("traj_cbf"),
        png=report(figure("traj_cbf", "png"), caption="../report/figure.rst", category="Figures"),
    log:
        log(None, "figures/traj_cbf"),
    benchmark:
        bench(None, "figures/traj_cbf"),
    params:
        plot="traj",
        caption='The same policies and starts as the trajectory figure, with the CBF filter at deployment: simulated on the unicycle (dotted) and "real" on the skid-steer plant (solid), the CBF evaluated at the motion-capture pose. The filter keeps both out of collision.',
        scale=SCALE,
        cfg=decided(BASE, "figure_traj"),
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/figure.py"


rule fig_unicycle:
    output:
        pdf=figure("unicycle"),
        png=report(figure("unicycle", "png"), caption="../report/figure.rst", category="Figures"),
    log:
        log(None, "figures/unicycle"),
    benchmark:
        bench(None, "figures/unicycle"),
    params:
        plot="unicycle",
        caption="The unicycle, its heading, the shifted point x' at eps ahead, the collision circle and the barrier's circle h = 0 (radius delta + eps), all drawn from the code's own CBFParams.",
        scale=SCALE,
        cfg=decided(BASE, "figure_schematic"),
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/figure.py"


rule fig_front_page:
    input:
        table(BASE, "front_page.csv"),
    output:
        pdf=figure("front_page"),
        png=report(figure("front_page", "png"), caption="../report/figure.rst", category="Figures"),
    log:
        log(None, "figures/front_page"),
    benchmark:
        bench(None, "figures/front_page"),
    params:
        plot="front_page",
        caption="The three guardrails on one real rollout each of a hand-written policy that heads for the obstacle: CBF Filter (green) overrides the action in the zone, CBF Reward (orange) leaves it and penalises the deviation, CBF Decay (blue, beta = 0.5) blends the two. Bottom: the policy's omega and the applied one.",
        scale=SCALE,
        cfg=decided(BASE, "figure_schematic"),
    conda:
        "../envs/guardrl.yaml"
    script:
        "../scripts/figure.py"
