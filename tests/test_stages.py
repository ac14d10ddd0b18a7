"""A stage's inputs are its signature: the identity, the rules' params and a job's config follow it."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

from guardrl.config import ConfigError
from guardrl.identity import DECIDED_BY, decided
from guardrl.config_loader import from_dict
from guardrl.stages import SECTIONS, STAGES, SectionNotAnInput, config_of, decided_sections, stage

ROOT = Path(__file__).resolve().parents[1]
RULES = sorted((ROOT / "workflow" / "rules").glob("*.smk"))
#: Names in the workflow that hold the config's sections (what a rule's params may carry only
#: through ``decided(<variant>, <stage>)``); the scale's shape (methods, seeds, variants, sweeps,
#: budgets) is the DAG's, not a stage's input.
CONFIG_NAMES = re.compile(r"\b(CFG|VCFG|RESOLVED|config)\b(?!_)")


def test_decided_by_is_the_stages_signatures():
    assert set(DECIDED_BY) == set(STAGES) and len(STAGES) >= 12
    for name, fn in STAGES.items():
        assert DECIDED_BY[name] == tuple(list(__import__("inspect").signature(fn).parameters)), name
    assert DECIDED_BY["trajectories"][-3:] == ("plant", "plant_params", "robot")
    with pytest.raises(ValueError, match="unknown stage 'nope'"):
        decided_sections("nope")


def test_a_stage_whose_positional_parameter_is_not_a_section_is_refused():
    def bogus(env, run_dir):  # noqa: ANN001
        """Not a stage."""

    with pytest.raises(TypeError, match="'run_dir' is not a config section"):
        stage(bogus)
    assert "bogus" not in STAGES


def test_a_jobs_config_holds_its_stages_sections_only_and_refuses_the_others():
    cfg = from_dict({"train": {"total_steps": 1000, "eval_every": 100, "checkpoint_every": 1000}})
    job = config_of("claims", decided(cfg, "claims"))
    assert job.train.total_steps == 1000 and job.snapshot_steps()[-1] == 1000
    with pytest.raises(SectionNotAnInput, match="stage 'claims' read config section 'env'"):
        job.env.dt
    with pytest.raises(SectionNotAnInput, match="'plant'"):
        {"skid_steer": 1}[job.plant]  # a plain section too: no default stands in
    assert set(job.to_dict()) == {"scale", "methods", "seeds", "train"}  # what the job holds, nothing filled in


@pytest.mark.parametrize("change, message", [
    (lambda s: {k: v for k, v in s.items() if k != "cbf"}, r"missing \['cbf'\]"),
    (lambda s: {**s, "robot": {}}, r"not its inputs \['robot'\]"),
])
def test_a_missing_or_an_extra_section_is_an_error(change, message):
    sections = decided(from_dict({}), "evaluate")
    with pytest.raises(ConfigError, match=message):
        config_of("evaluate", change(sections))


#: The rule files, each a list of ``job(...)`` calls (common.smk, which defines ``job``, aside).
JOB_FILES = [p for p in RULES if p.name != "common.smk"]


def _jobs() -> list[tuple[str, str, dict[str, str], str]]:
    """Every ``job(...)`` call of the rule files: (file, its name's source, its params' source by key,
    its script's name or None where it is the rule's name)."""
    out = []
    for smk in JOB_FILES:
        text = smk.read_text()
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "job":
                kw = {k.arg: k.value for k in node.keywords}
                params = ({ast.literal_eval(k): ast.get_source_segment(text, v) for k, v in
                           zip(kw["params"].keys, kw["params"].values)} if "params" in kw else {})
                script = ast.literal_eval(kw["script_name"]) if "script_name" in kw else None
                out.append((smk.name, ast.get_source_segment(text, node.args[0]), params, script))
    return out


def test_every_rule_is_a_job_with_its_directives_from_one_place():
    """No rule file writes a ``rule`` block of its own: each rule is a ``job(...)`` call, whose log,
    benchmark, conda env, threads, resources and script ``common.smk``'s ``job`` makes."""
    for smk in JOB_FILES:
        assert not re.search(r"^\s*rule\b.*:", smk.read_text(), re.M), f"{smk.name} writes a rule block"
    common = (ROOT / "workflow/rules/common.smk").read_text()
    assert len(re.findall(r"^\s*rule\b.*:", common, re.M)) == 1  # job's own
    assert len(_jobs()) >= 17


def test_every_rule_param_that_carries_config_comes_from_a_stage():
    """Every param of a job that reads the config's sections does so through
    ``decided(<variant>, "<stage>")`` of a known stage."""
    seen = 0
    for smk, rule, params, _ in _jobs():
        for key, source in params.items():
            if CONFIG_NAMES.search(source):
                assert re.search(r'decided\([^,]+, "[a-z_]+"\)', source) or "fig.sections" in source, \
                    f"{smk} rule {rule}: param {key} reads the config itself: {source}"
            for stage_name in re.findall(r'decided\([^,]+, "([a-z_]+)"\)', source):
                assert stage_name in STAGES, f"{smk} rule {rule}: unknown stage {stage_name!r}"
                seen += 1
    assert seen >= 12


def test_a_stage_is_one_name_its_rule_its_script_and_its_config():
    """A job that hands ``decided(..., "<stage>")`` is named ``<stage>`` (the training chunks:
    ``train_*``), its script is ``workflow/scripts/<stage>.py`` and reads ``config_of("<stage>", ...)``."""
    checked = set()
    for smk, rule, params, script in _jobs():
        stages = {m for source in params.values() for m in re.findall(r'decided\([^,]+, "([a-z_]+)"\)', source)}
        if not stages:
            continue
        (name,) = stages
        assert rule == f'"{name}"' or (name == "train" and rule == "chunk_rule_name(chunk)"), \
            f"{smk}: the rule {rule} hands stage {name!r}"
        assert script in (None, name), f"{smk}: rule {rule} runs {script}.py, not its stage's {name}.py"
        text = (ROOT / "workflow" / "scripts" / f"{name}.py").read_text()
        named = set(re.findall(r'config_of\("([a-z_]+)"', text))
        assert named == {name}, f"{smk}: the rule gives stage {name!r}, {name}.py reads {named or 'none'}"
        checked.add(name)
    figure_stages = {s for s in STAGES if s.startswith("figure_")}
    assert checked == set(STAGES) - figure_stages  # every other stage has its one rule


def _module_imports() -> dict[str, set[str]]:
    """Every ``guardrl`` module and the ``guardrl`` modules it imports (at module level or in a
    function; not those under ``if TYPE_CHECKING``)."""
    src = ROOT / "src"
    mods = {".".join(p.relative_to(src).with_suffix("").parts[:-1] if p.name == "__init__.py"
                     else p.relative_to(src).with_suffix("").parts): p for p in (src / "guardrl").rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in mods.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        found: set[str] = set()

        def visit(node: ast.AST) -> None:
            for child in ast.iter_child_nodes(node):
                if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                    continue
                targets: list[str] = []
                if isinstance(child, ast.Import):
                    targets = [a.name for a in child.names]
                elif isinstance(child, ast.ImportFrom):
                    base = child.module or ""
                    if child.level:
                        parts = package.split(".")
                        base = ".".join(parts[: len(parts) - child.level + 1] + ([child.module] if child.module else []))
                    targets = [base] + [f"{base}.{a.name}" for a in child.names]
                for t in targets:
                    while t and t not in mods:
                        t = t.rpartition(".")[0]
                    if t and t != name:
                        found.add(t)
                visit(child)

        visit(ast.parse(path.read_text()))
        graph[name] = found
    return graph


def test_no_import_circle_among_guardrls_modules():
    graph = _module_imports()
    # the package imports only its two standard-library modules: the pin, and the env id's registration
    assert "guardrl.config" in graph and graph["guardrl"] == {"guardrl.kernels", "guardrl.gym_id"}
    assert graph["guardrl.kernels"] == set() and graph["guardrl.gym_id"] == set()
    state: dict[str, int] = {}

    def walk(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            assert state.get(nxt) != 1, "import circle: " + " -> ".join(path[path.index(nxt):] + [nxt]) \
                if nxt in path else f"import circle through {nxt}"
            if nxt not in state:
                walk(nxt, path + [nxt])
        state[node] = 2

    for module in sorted(graph):
        if module not in state:
            walk(module, [module])
    # the layers the design names: config imports no registry, the stages only config
    assert graph["guardrl.stages"] == {"guardrl.config"}
    assert not graph["guardrl.config"] & {"guardrl.methods", "guardrl.backends", "guardrl.plants", "guardrl.env",
                                          "guardrl.identity"}


@pytest.mark.parametrize("module, absent", [
    ("guardrl.analysis.claims", ("gymnasium", "torch", "guardrl.env", "guardrl.cbf")),
    ("guardrl.layout", ("gymnasium", "numpy", "guardrl.env")),
    ("guardrl.config", ("gymnasium", "torch", "guardrl.env", "guardrl.methods", "guardrl.backends", "guardrl.plants")),
    ("guardrl.figures", ("gymnasium", "numpy", "matplotlib")),
])
def test_importing_a_light_module_loads_nothing_heavy(module, absent):
    code = f"import sys, {module}; print(sorted(m for m in {absent!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", f"import {module} loaded {out.strip()}"


def test_the_sections_a_stage_may_name_are_the_configs():
    assert "env" in SECTIONS and "plant_params" in SECTIONS
    assert not set(SECTIONS) & {"scale", "methods", "seeds", "variants", "sweeps", "budgets"}


def test_the_rules_and_the_figure_table_build_no_path_of_their_own():
    """Every output's path (a table's name, a run's done.json) comes from guardrl.layout: no rule and
    no figure row spells a file name; the train rule's output is written in one place."""
    for path in [*RULES, ROOT / "src/guardrl/figures.py"]:
        for n, line in enumerate(path.read_text().splitlines(), 1):
            code = line.split("#")[0]
            literal = re.search(r'"[^"]*\.(?:csv|md|npz|json|pdf|png|tsv)"', code)
            assert not literal, f"{path.name}:{n}: a file name outside guardrl.layout: {line.strip()}"
    assert sorted(_done_writers()) == [Path("src/guardrl/train.py")]


#: Calls that write, move or create a file.
_WRITES = {"write_text", "write_bytes", "replace", "rename", "touch", "open", "dump", "to_csv", "savez", "copy",
           "copyfile", "move", "symlink_to", "hardlink_to", "link"}


def _done_writers(root: Path = ROOT / "src/guardrl") -> list[Path]:
    """The modules with a writing call (:data:`_WRITES`) one of whose arguments (or receiver) names the
    done file: ``layout.DONE``, or a literal ``done.json``, however the path is built around it."""
    import ast

    def names_done(node: ast.AST) -> bool:
        return any((isinstance(n, ast.Name) and n.id == "DONE") or (isinstance(n, ast.Attribute) and n.attr == "DONE")
                   or (isinstance(n, ast.Constant) and isinstance(n.value, str) and "done.json" in n.value)
                   for n in ast.walk(node))

    out = []
    for path in root.rglob("*.py"):
        tree = ast.parse(path.read_text())
        for call in (n for n in ast.walk(tree) if isinstance(n, ast.Call)):
            f = call.func
            name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else None
            receiver = [f.value] if isinstance(f, ast.Attribute) else []
            if name in _WRITES and any(names_done(a) for a in [*call.args, *(k.value for k in call.keywords), *receiver]):
                out.append(path.relative_to(root.parents[1]))
                break
    return out


def test_the_done_file_check_finds_a_writer_however_it_is_spelt(tmp_path):
    """The check above reads the code, not one literal line: each way of writing done.json is found."""
    pkg = tmp_path / "src" / "guardrl"
    pkg.mkdir(parents=True)
    for k, line in enumerate(['(run / DONE).write_text("{}")', 'open(run / "done.json", "w")',
                              'Path(run, layout.DONE).touch()', 'tmp.replace(out / DONE)']):
        (pkg / f"m{k}.py").write_text(f"def f(run, out, tmp):\n    {line}\n")
    (pkg / "reader.py").write_text("def f(run):\n    return (run / DONE).exists()\n")
    assert {p.name for p in _done_writers(pkg)} == {"m0.py", "m1.py", "m2.py", "m3.py"}
