# Helpers shared by the rules: the checked config and its variants, every path, the targets.
# Every path of the workflow is built here (from guardrl.layout's Layout); rules call these.
import re

from guardrl.backends import backend_spec
from guardrl.config import BASE_VARIANT
from guardrl.config_loader import from_dict
from guardrl.identity import decided as decided_by, owner as owner_of, resolved
from guardrl.figures import FIGURES as FIGURE_ROWS
from guardrl.layout import VARIANT_TABLES, Layout, T
from guardrl.recordings import recording_files
from guardrl.stages import CLAIMS_VALUE_METHODS

CFG = from_dict(config, source=CONFIG_SOURCE)
SCALE = CFG.scale
LAYOUT = Layout(SCALE)
RES = LAYOUT.results
FIG = LAYOUT.figures
RECORDINGS = LAYOUT.recordings
METHOD_NAMES = list(CFG.methods)
SEEDS = list(CFG.seeds)
BASE = BASE_VARIANT
VARIANTS = CFG.variant_names()
VCFG = {v: CFG.variant(v) for v in VARIANTS}


RESOLVED = {v: resolved(c) for v, c in VCFG.items()}


def decided(variant, stage):
    """The config sections that decide a job of ``stage`` (guardrl.identity.DECIDED_BY): its params,
    so that a change reruns it and nothing else does."""
    return decided_by(VCFG[variant], stage)


# -- which variant's files a variant reuses ---------------------------------------------------
def owner(stage, variant):
    """The variant whose folder holds ``variant``'s output of ``stage`` (guardrl.identity.owner)."""
    return owner_of(VCFG, stage, variant)


def owned(stage):
    """The variants that compute ``stage`` themselves (the others reuse theirs)."""
    return [v for v in VARIANTS if owner(stage, v) == v]


# -- paths ------------------------------------------------------------------------------------
# guardrl.layout's, for this scale: functions of (variant, method, seed, ...); pass wildcards as
# "{variant}" etc. in a rule's output.
vres = LAYOUT.variant
run_dir = LAYOUT.run_dir
eval_csv = LAYOUT.eval_csv
values_csv = LAYOUT.values_csv
trajectory_csv = LAYOUT.trajectory_csv
policy_file = LAYOUT.policy_file
table = LAYOUT.table
scale_table = LAYOUT.scale_table
log = LAYOUT.log
bench = LAYOUT.bench
figure = LAYOUT.figure


run_done = LAYOUT.done_file


def per_seed(path, methods=None):
    """``path(method, seed)`` for every method (or ``methods``) and seed."""
    return [path(m, s) for m in (methods or METHOD_NAMES) for s in SEEDS]


def trained(variant, method, seed):
    """The done.json of the run ``variant`` evaluates (its own, or the one it shares)."""
    return run_done(owner("train", variant), method, seed)


# -- training jobs ----------------------------------------------------------------------------
def chunks(items, size):
    return [items[i : i + size] for i in range(0, len(items), size)]


#: The training backend (guardrl.backends.BACKENDS): one job per seed (max_seeds 1), or per chunk of seeds.
BACKEND = backend_spec(CFG.train.backend)

#: Seeds trained together by one job of a many-seed backend (the same for every variant).
SEED_CHUNKS = chunks(SEEDS, min(CFG.train.seeds_per_job, BACKEND.max_seeds or len(SEEDS)))


def chunk_label(chunk):
    return f"seeds{chunk[0]}-{chunk[-1]}" if len(chunk) > 1 else f"seed{chunk[0]}"


def chunk_rule_name(chunk):
    return f"train_{chunk_label(chunk).replace('-', '_')}"


def train_runtime(variant, n_seeds):
    """Minutes a training job of n_seeds seeds asks for (at the backend's planned seed-steps per second)."""
    cfg = VCFG[variant]
    seconds = cfg.train.total_steps * n_seeds / backend_spec(cfg.train.backend).planned_steps_per_s
    return max(30, int(seconds / 60))


# -- what the claims read ---------------------------------------------------------------------
#: Methods whose value maps the claims read (F6).
VALUE_CLAIM_METHODS = [m for m in CLAIMS_VALUE_METHODS if m in METHOD_NAMES]


def claims_inputs(variant):
    """What a variant's claims read: every evaluation, Decay's and Filter's value maps, the w/o CBF trajectories."""
    ev, va = owner("evaluate", variant), owner("values", variant)
    return {
        "episodes": per_seed(lambda m, s: eval_csv(ev, m, s)),
        "values": per_seed(lambda m, s: values_csv(va, m, s), methods=VALUE_CLAIM_METHODS),
        "traj": table(variant, T.traj_without_cbf),
    }


# -- the sweeps the scale declares ------------------------------------------------------------
#: Per swept key ("cbf.eps"), the variants on it and the key's value in each (base first), as the
#: scale's ``sweeps:`` declares them (guardrl.config checked that each variant sets its key alone).
SWEEPS = CFG.sweep_points()
SWEPT_VARIANTS = sorted({v for points in SWEEPS.values() for v in points}, key=VARIANTS.index)

#: The budget sweep, as the scale's ``budgets:`` declares it: each variant and its T (every run's
#: schedules end at its own T), in increasing T.
BUDGETS = dict(sorted(((v, VCFG[v].train.total_steps) for v in CFG.budgets), key=lambda kv: kv[1]))


# -- the figures: one rule per row of guardrl.figures.FIGURES ---------------------------------
def figure_names(fig):
    """The figures a row makes at this scale: one per declared sweep key for ``ablation_{key}``,
    none where the scale lacks a method it needs or the sweep it draws."""
    if fig.when == "sweeps":
        return [fig.name.format(key=k) for k in SWEEPS]
    if fig.when == "budgets" and not BUDGETS:
        return []
    return [fig.name] if set(fig.methods) <= set(METHOD_NAMES) else []


def figure_inputs(fig):
    """The tables a row draws: the base variant's (``{method}``: one per method) or the scale's."""
    if fig.level == "scale":
        return [scale_table(t) for t in fig.tables]
    return [table(BASE, t.format(method=m)) for t in fig.tables for m in (METHOD_NAMES if "{method}" in t else [None])]


def figure_rule_name(name):
    safe = re.sub(r"\W", "_", name)
    return f"fig_{safe}"


FIGURES = [figure(n) for f in FIGURE_ROWS if f.when != "on demand" for n in figure_names(f)]
TABLES = [table(v, name) for v in VARIANTS for name in VARIANT_TABLES]
if len(VARIANTS) > 1:
    TABLES += [scale_table(T.claims_by_variant)]
if SWEEPS:
    TABLES += [scale_table(T.ablation), scale_table(T.ablation_md)]
if BUDGETS:
    TABLES += [scale_table(T.budget_sweep)]


# -- every rule, from one place ---------------------------------------------------------------
# A function, not a loop of rules (Snakemake evaluates a rule's script expression again when
# its job runs, where a loop's variable holds its last value): a function's arguments stay each rule's.
#: The conda environment every job runs in.
ENV = "../envs/guardrl.yaml"


def _args(value):
    """A directive's positional and named arguments from a list (positional) or a dict (named)."""
    return (list(value), {}) if isinstance(value, (list, tuple)) else ([], dict(value))


def job(name, *, input=(), output=(), at=None, each=None, params=None, threads=1, priority=0,
        mem_mb=1000, runtime=5, script_name=None):
    """Rule ``name``: its inputs, outputs and params as given (a list, or a dict of named ones),
    and what every job shares made here, once: its log and benchmark under ``at``'s folder (a
    variant, or None for the scale's) as ``each`` (the rule's name by default), its threads,
    priority, memory (MB) and minutes (None: the profile's default), the conda env, and its
    script, ``workflow/scripts/<script_name or name>.py``. (Not ``script``: the rule's run function
    calls Snakemake's ``script()``, which a parameter of that name would hide.)"""
    inputs, named_inputs = _args(input)
    outputs, named_outputs = _args(output)
    resources = {k: v for k, v in (("mem_mb", mem_mb), ("runtime", runtime)) if v is not None}

    rule:
        name:
            name
        input:
            *inputs,
            **named_inputs,
        output:
            *outputs,
            **named_outputs,
        log:
            log(at, each or name),
        benchmark:
            bench(at, each or name)
        params:
            **(params or {}),
        threads: threads
        priority: priority
        resources:
            **resources,
        conda:
            ENV
        script:
            f"../scripts/{script_name or name}.py"
