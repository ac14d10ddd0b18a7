# Helpers shared by the rules: the checked config, paths, and the list of targets.
import os

from guardrl.config import from_dict

CFG = from_dict(config, source=f"workflow/config/{config.get('scale', 'laptop')}.yaml")
SCALE = CFG.scale
RES = f"results/{SCALE}"
RESOLVED = CFG.to_dict()
METHOD_NAMES = list(CFG.methods)
SEEDS = list(CFG.seeds)


def sections(*names):
    """The resolved config sections a job depends on (its params, so that a change reruns it)."""
    return {name: RESOLVED[name] for name in names}


def run_done(method, seed):
    return f"{RES}/runs/{method}/seed{seed}/done.json"


def run_dir(wildcards):
    return f"{RES}/runs/{wildcards.method}/seed{wildcards.seed}"


def per_seed(pattern, methods=None):
    return expand(pattern, method=methods or METHOD_NAMES, seed=SEEDS)


def value_panels(all_methods):
    """(method, step) panels: the paper's three, or every method at every heatmap step."""
    first, last = CFG.value_steps()[0], CFG.value_steps()[-1]
    if all_methods:
        return [(m, s) for s in CFG.value_steps() for m in METHOD_NAMES]
    return [("cbf_decay", first), ("cbf_filter", last), ("cbf_decay", last)]


FIGURE_NAMES = ["rew_ep_length", "value_func", "value_func_all", "traj", "traj_cbf", "unicycle", "front_page"]
FIGURES = expand("figures/{name}.pdf", name=FIGURE_NAMES)
TABLES = [
    f"{RES}/tables/eval_runs.csv",
    f"{RES}/tables/eval_summary.csv",
    f"{RES}/tables/final_summary.csv",
    f"{RES}/tables/final_summary.md",
    f"{RES}/tables/sim2real_gap.csv",
    f"{RES}/tables/sim2real_gap.md",
]
