# Helpers shared by the rules: the checked config, paths, and the list of targets.
import os

from guardrl.config import from_dict

CFG = from_dict(config, source=f"workflow/config/{config.get('scale', 'laptop')}.yaml")
SCALE = CFG.scale
RES = f"results/{SCALE}"
RESOLVED = CFG.to_dict()
del RESOLVED["train"]["seeds_per_job"]  # how seeds are grouped into jobs changes no number
METHOD_NAMES = list(CFG.methods)
SEEDS = list(CFG.seeds)


def chunks(items, size):
    return [items[i : i + size] for i in range(0, len(items), size)]


#: Seeds trained together by one job of the vectorized backend.
SEED_CHUNKS = chunks(SEEDS, CFG.train.seeds_per_job)


def chunk_label(chunk):
    return f"seeds{chunk[0]}-{chunk[-1]}" if len(chunk) > 1 else f"seed{chunk[0]}"


def chunk_rule_name(chunk):
    return f"train_{chunk_label(chunk).replace('-', '_')}"


#: Seed-steps per second per core that the SLURM runtime plans for, per backend: about half
#: of what bench/training_throughput.py measured at SB3's [256, 256] networks (sb3 ~75,
#: vectorized ~140 at 10 seeds), so a slower node still finishes; twice that on a retry.
STEPS_PER_S = {"sb3": 40, "vectorized": 70}


def train_runtime(n_seeds):
    """Minutes a training job of n_seeds seeds asks for."""
    seconds = CFG.train.total_steps * n_seeds / STEPS_PER_S[CFG.train.backend]
    return max(30, int(seconds / 60))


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


#: Methods whose value maps the claims read (F6).
VALUE_CLAIM_METHODS = [m for m in ("cbf_decay", "cbf_filter") if m in METHOD_NAMES]

def claims_inputs():
    """What the claims read: every evaluation, Decay's and Filter's value maps, the w/o CBF trajectories."""
    return {
        "episodes": per_seed(f"{RES}/eval/{{method}}/seed{{seed}}.csv"),
        "values": per_seed(f"{RES}/values/{{method}}/seed{{seed}}.csv", methods=VALUE_CLAIM_METHODS),
        "traj": f"{RES}/tables/traj_without_cbf.csv",
    }


FIGURE_NAMES = ["rew_ep_length", "value_func", "value_func_all", "traj", "traj_cbf", "unicycle", "front_page",
                "claims_budget"]
FIGURES = expand("figures/{name}.pdf", name=FIGURE_NAMES)
TABLES = [
    f"{RES}/tables/eval_runs.csv",
    f"{RES}/tables/eval_summary.csv",
    f"{RES}/tables/final_summary.csv",
    f"{RES}/tables/final_summary.md",
    f"{RES}/tables/sim2real_gap.csv",
    f"{RES}/tables/sim2real_gap.md",
    f"{RES}/tables/claims.csv",
    f"{RES}/tables/claims.md",
    f"{RES}/tables/claims_by_budget.csv",
]
