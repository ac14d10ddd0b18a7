"""The documentation's generated pages: rendered from the published tables, never typed.

Every file under ``docs/templates/`` is a Jinja2 template of the file at the same path under the
repository's root (``docs/templates/README.md.j2`` renders ``README.md``;
``docs/templates/docs/results/laptop.md.j2`` renders ``docs/results/laptop.md``). A template holds
the prose that must stay human; its numbers come from the functions this module hands it
(:func:`context`): the figure table from :data:`guardrl.figures.FIGURES`, each published table
read from ``docs/figures/``, the headline verdicts, the config reference from the config
dataclasses and the schema, the rule graph from Snakemake. ``guardrl docs`` writes them;
``guardrl docs --check`` (and ``tests/test_docs.py``) fails where a committed page differs from
its render, so a changed table without its page, or a hand-edited number, cannot land.
"""

from __future__ import annotations

import ast
import inspect
import re
import subprocess
import sys
import textwrap
from dataclasses import MISSING, dataclass, fields, is_dataclass
from pathlib import Path
from typing import Any

import pandas as pd

__all__ = ["PUBLISHED", "Published", "TEMPLATES", "ablation_cell", "check", "config_reference", "context", "figure_table", "headline",
           "interval_text", "render", "rulegraph", "scale_variants", "sweep_cell", "sweep_trend", "sweep_values", "write"]

#: Where the templates live, relative to the repository's root.
TEMPLATES = "docs/templates"


@dataclass(frozen=True)
class Published:
    """One published run's verdicts, as the results pages and the headline table read them."""

    name: str
    """Its results page's name (``docs/results/<name>.md``)."""
    scale: str
    """The scale that made it (``workflow/config/<scale>.yaml``)."""
    claims: str
    """Its claims table, relative to the repository's root."""
    total_steps: int | None = None
    """T of every row; None where the table has a ``total_steps`` column (the budget sweep)."""

    @property
    def page(self) -> str:
        return f"docs/results/{self.name}.md"


#: The published claims tables, in the order a tie in T is broken (the later wins).
PUBLISHED: tuple[Published, ...] = (
    Published("laptop", "laptop", "docs/figures/claims.csv", 120_000),
    Published("budget", "budget", "docs/figures/budget_sweep.csv"),
    Published("workstation", "workstation", "docs/figures/workstation/claims.csv", 280_000),
)


def _steps(n: float) -> str:
    """A step count as the pages write it: 120k, 1M, 5M."""
    n = int(n)
    for unit, size in (("M", 1_000_000), ("k", 1_000)):
        if n >= size:
            return f"{n / size:g}{unit}"
    return str(n)


def interval_text(row: pd.Series) -> str:
    """A claims row's value and 95% interval as the pages print them: ``8.53 [5.27, 10]``."""
    if pd.isna(row["value"]):
        return ""
    def num(x: float) -> str:
        return "-inf" if x == float("-inf") else "inf" if x == float("inf") else f"{x:.3g}"
    if pd.isna(row["ci_low"]):
        return num(row["value"])
    return f"{num(row['value'])} [{num(row['ci_low'])}, {num(row['ci_high'])}]"


def claims_rows(root: Path, pub: Published) -> pd.DataFrame:
    """A published claims table with its T per row."""
    table = pd.read_csv(root / pub.claims)
    if pub.total_steps is not None:
        table["total_steps"] = pub.total_steps
    return table.assign(source=pub.name, scale=pub.scale)


def headline(root: Path, prefix: str = "") -> str:
    """Each finding's verdict at the longest T it was judged at (not "not computed"), as Markdown;
    each row links to its results page (``prefix``: the pages' folder as seen from the page)."""
    tables = pd.concat([claims_rows(root, p) for p in PUBLISHED], ignore_index=True)
    judged = tables[tables["verdict"] != "not computed"]
    order = {p.name: i for i, p in enumerate(PUBLISHED)}
    best = (judged.assign(_o=judged["source"].map(order)).sort_values(["total_steps", "_o"])
            .groupby("id", sort=False).tail(1).set_index("id"))
    ids = list(dict.fromkeys(tables["id"]))
    lines = ["| finding | claim | verdict | value [95% interval] | T | seeds | scale | rules |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for cid in ids:
        if cid not in best.index:
            continue
        r = best.loc[cid]
        link = f"[{r['source']}]({prefix}results/{r['source']}.md)"
        lines.append(f"| {cid} | {r['finding']} ({r['claimed']}) | **{r['verdict']}** | {interval_text(r)} | "
                     f"{_steps(r['total_steps'])} | {r['n']} | {link} | {r['rules']} |")
    return "\n".join(lines)


def claims_table(root: Path, path: str, variant: str | None = None) -> str:
    """A published claims table (or one variant's rows of the budget sweep) as Markdown; the rules
    it did not compute (no runs of their methods) are named below it, not tabulated."""
    table = pd.read_csv(root / path)
    if variant is not None:
        table = table[table["variant"] == variant]
    skipped = table[table["verdict"] == "not computed"]
    table = table[table["verdict"] != "not computed"]
    lines = ["| finding | claim | verdict | value [95% interval] | interval | seeds | seeds needed | Holm | rules |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for _, r in table.iterrows():
        def text(key: str) -> str:
            return "" if key not in r or pd.isna(r[key]) else str(r[key])
        lines.append(f"| {r['id']} | {r['finding']} ({r['claimed']}) | {r['verdict']} | {interval_text(r)} | "
                     f"{text('interval')} | {r['n']} | {text('n_needed')} | {text('holm')} | {text('rules')} |")
    if len(skipped):
        lines += ["", "Not computed (no runs of their methods): " + ", ".join(skipped["id"]) + "."]
    return "\n".join(lines)


#: A verdict as the along-T table abbreviates it.
_SHORT = {"reproduced": "R", "not reproduced": "NR", "inconclusive": "inc", "not computed": "not computed"}


def sweep_trend(root: Path, path: str = "docs/figures/budget_sweep.csv") -> str:
    """The budget sweep as one table along T: a row per rule any point judged, a column per point
    (shortest first), each cell "value [95% interval] verdict", reproduced in bold; the key below."""
    table = pd.read_csv(root / path)
    points = budget_variants(root, path)
    judged = table[table["verdict"] != "not computed"]["id"].unique()
    cells = table.set_index(["variant", "id"])
    head = " | ".join(f"T = {_steps(t)}" + (" (base)" if v == "base" else "") for v, t in points)
    lines = [f"| id | {head} |", "| --- |" + " --- |" * len(points)]
    for cid in [c for c in dict.fromkeys(table["id"]) if c in judged]:
        row = []
        for variant, _ in points:
            if (variant, cid) not in cells.index:
                row.append("")
                continue
            r = cells.loc[(variant, cid)]
            text = f"{interval_text(r)} {_SHORT[r['verdict']]}".strip()
            row.append(f"**{text}**" if r["verdict"] == "reproduced" else text)
        lines.append(f"| {cid} | " + " | ".join(row) + " |")
    by_rules: dict[str, list[str]] = {}
    for v, t in points:
        rows = table[(table["variant"] == v) & (table["verdict"] != "not computed")]
        labels = rows["rules"].value_counts()
        for label in labels.index:  # a point re-judged in part names its rules under each label
            ids = list(rows.loc[rows["rules"] == label, "id"])
            part = "" if len(labels) == 1 or label == labels.index[0] else f" ({', '.join(ids)})"
            by_rules.setdefault(label, []).append(_steps(t) + part)
    rules = "; ".join(f"{label}: {', '.join(ts)}" for label, ts in by_rules.items())
    lines += ["", f"R reproduced, NR not reproduced, inc inconclusive. The rules that judged each T: {rules}."]
    return "\n".join(lines)


def scale_variants(root: Path, scale: str) -> list[str]:
    """A scale's variants, base first, as its file declares them (``workflow/config/<scale>.yaml``)."""
    from guardrl.config_loader import load_config

    return load_config(root / "workflow" / "config" / f"{scale}.yaml").variant_names()


def sweep_cell(root: Path, variant: str, cid: str, path: str = "docs/figures/budget_sweep.csv") -> str:
    """One rule at one budget point, as the prose quotes it: ``8.57 [7.71, 9.43], reproduced``."""
    table = pd.read_csv(root / path)
    rows = table[(table["variant"] == variant) & (table["id"] == cid)]
    if rows.empty:
        raise KeyError(f"{path} has no row for variant {variant!r}, rule {cid!r}")
    r = rows.iloc[0]
    return r["verdict"] if r["verdict"] == "not computed" else f"{interval_text(r)}, {r['verdict']}"


def sweep_values(root: Path, cid: str, path: str = "docs/figures/budget_sweep.csv") -> str:
    """One rule's value at every budget point, shortest T first: ``1.47, 2.23, 2.73 at 30k, 60k, 120k``."""
    table = pd.read_csv(root / path).set_index(["variant", "id"])
    points = [(v, t) for v, t in budget_variants(root, path) if (v, cid) in table.index
              and table.loc[(v, cid), "verdict"] != "not computed"]
    values = ", ".join(f"{table.loc[(v, cid), 'value']:.3g}" for v, _ in points)
    return f"{values} at {', '.join(_steps(t) for _, t in points)}"


def ablation_cell(root: Path, variant: str, method: str, metric: str,
                  path: str = "docs/figures/ablation/ablation.csv") -> str:
    """One cell of the published ablation table (``guardrl.analysis.ablation``: a variant's final-window
    seed mean of a metric for a method, with its 95% interval), as the prose quotes it: ``3.93 [2.27, 5.4]``."""
    table = pd.read_csv(root / path)
    rows = table[(table["variant"] == variant) & (table["method"] == method) & (table["metric"] == metric)]
    if rows.empty:
        raise KeyError(f"{path} has no row for variant {variant!r}, method {method!r}, metric {metric!r}")
    r = rows.iloc[0]
    return interval_text(pd.Series({"value": r["mean"], "ci_low": r["ci_low"], "ci_high": r["ci_high"]}))


def budget_variants(root: Path, path: str = "docs/figures/budget_sweep.csv") -> list[tuple[str, int]]:
    """The budget sweep's points, (variant, T), shortest first."""
    table = pd.read_csv(root / path)[["variant", "total_steps"]].drop_duplicates()
    return [(v, int(t)) for v, t in table.sort_values("total_steps").itertuples(index=False)]


def include(root: Path, path: str) -> str:
    """A file that the pipeline wrote (a Markdown table), verbatim."""
    return (root / path).read_text().rstrip("\n")


def _declaring_scale(key: str, root: Path) -> str:
    """The first scale (``workflow/config/<scale>.yaml``) that declares ``key`` (budgets, sweeps)."""
    import yaml

    for path in sorted((root / "workflow/config").glob("*.yaml")):
        if key in (yaml.safe_load(path.read_text()) or {}):
            return path.stem
    return "<scale>"


def figure_table(root: Path) -> str:
    """Every figure of :data:`guardrl.figures.FIGURES`: its rule target, what it shows, its tables."""
    from guardrl.figures import FIGURES
    from guardrl.layout import Layout

    lines = ["| figure | rule target | what it shows | drawn from |", "| --- | --- | --- | --- |"]
    for f in FIGURES:
        scale = {"budgets": _declaring_scale("budgets", root), "sweeps": _declaring_scale("sweeps", root)}.get(
            f.when, "laptop")
        layout = Layout(scale)
        name = f.name.replace("{key}", "<key>")
        where = f"results/{scale}/tables/" if f.level == "scale" else "results/<scale>/base/tables/"
        tables = ", ".join(f"`{where}{t}`" for t in f.tables) or "the config alone"
        shows = f.caption.split(". ")[0].split(": ")[0]
        shows = shows if len(shows) <= 110 else shows[:107].rsplit(" ", 1)[0] + " ..."
        made = {"always": "", "on demand": " (on demand)"}.get(f.when, "")
        lines.append(f"| `{name}`{made} | `{layout.figures}/{name}.pdf` | {shows} | {tables} |")
    return "\n".join(lines)


def _attribute_docs(cls: type) -> dict[str, str]:
    """The docstrings under a dataclass's fields (the string literal after each annotated name)."""
    body = ast.parse(textwrap.dedent(inspect.getsource(cls))).body[0].body  # type: ignore[attr-defined]
    docs = {}
    for node, after in zip(body, body[1:]):
        if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and isinstance(after, ast.Expr)
                and isinstance(after.value, ast.Constant) and isinstance(after.value.value, str)):
            docs[node.target.id] = " ".join(after.value.value.split())
    return docs


def _bounds(prop: dict[str, Any], defs: dict[str, Any]) -> str:
    if "$ref" in prop:
        prop = {**defs[prop["$ref"].split("/")[-1]], **{k: v for k, v in prop.items() if k != "$ref"}}
    parts = []
    for key, sign in (("minimum", ">="), ("exclusiveMinimum", ">"), ("maximum", "<="), ("exclusiveMaximum", "<")):
        if key in prop:
            parts.append(f"{sign} {prop[key]:g}")
    if "enum" in prop:
        parts.append("one of " + ", ".join(f"`{v}`" for v in prop["enum"]))
    if "items" in prop and isinstance(prop["items"], dict):
        inner = _bounds(prop["items"], defs)
        if inner:
            parts.append(f"items {inner}")
    return "; ".join(parts)


def _default(f: Any) -> Any:
    if f.default is not MISSING:
        return f.default
    if f.default_factory is not MISSING:
        return f.default_factory()
    return MISSING


def config_sections() -> list[tuple[str, type]]:
    """The config's sections that are dataclasses: (key, class), in :class:`~guardrl.config.Config`'s order."""
    from guardrl.config import Config

    return [(f.name, type(_default(f))) for f in fields(Config) if is_dataclass(_default(f))]


def config_reference() -> str:
    """One table per config section: each key's type, default, schema bounds and one line of doc,
    read from the config dataclasses and the schema (:func:`guardrl.config.schema`)."""
    from guardrl.config import Config, schema

    full = schema()
    defs = full.get("$defs", {})
    out = []
    top = [f for f in fields(Config) if not is_dataclass(_default(f))]
    docs = _attribute_docs(Config)
    out += ["## Top level", "", "| key | default | schema | doc |", "| --- | --- | --- | --- |"]
    for f in top:
        prop = full["properties"].get(f.name, {})
        out.append(f"| `{f.name}` | `{_default(f)!r}` | {_bounds(prop, defs)} | {docs.get(f.name, '')} |")
    for key, cls in config_sections():
        docs = _attribute_docs(cls)
        props = full["properties"][key].get("properties", {})
        out += ["", f"## `{key}`: {cls.__name__}", "", " ".join((cls.__doc__ or "").split()), "",
                "| key | default | schema | doc |", "| --- | --- | --- | --- |"]
        for f in fields(cls):
            if not f.init:
                continue
            value = _default(f)
            shown = "" if value is MISSING else f"`{value!r}`"
            out.append(f"| `{key}.{f.name}` | {shown} | {_bounds(props.get(f.name, {}), defs)} | "
                       f"{docs.get(f.name, '').replace('|', '/')} |")
    return "\n".join(out)


def rulegraph(root: Path) -> str:
    """The default scale's rule graph, as Snakemake draws it (``--rulegraph mermaid-js --forceall``),
    its nodes in Snakemake's order and its edges sorted (Snakemake writes them in set order)."""
    import os

    snakemake = Path(sys.executable).with_name("snakemake")
    out = subprocess.run([str(snakemake), "--rulegraph", "mermaid-js", "--forceall", "--quiet"], cwd=root,
                         capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONHASHSEED": "0"}).stdout
    lines = out[out.index("flowchart"):].rstrip("\n").splitlines()
    edges = sorted((line for line in lines if "-->" in line), key=lambda e: [int(x) for x in re.findall(r"\d+", e)])
    return "\n".join([line for line in lines if "-->" not in line] + edges)


def context(root: Path) -> dict[str, Any]:
    """What a template may call: every function of its page's numbers, bound to the repository."""
    return {
        "headline": lambda prefix="": headline(root, prefix),
        "claims_table": lambda path, variant=None: claims_table(root, path, variant),
        "budget_variants": lambda: budget_variants(root),
        "sweep_trend": lambda: sweep_trend(root),
        "variants": lambda scale: scale_variants(root, scale),
        "sweep_cell": lambda variant, cid: sweep_cell(root, variant, cid),
        "sweep_values": lambda cid: sweep_values(root, cid),
        "ablation_cell": lambda variant, method, metric: ablation_cell(root, variant, method, metric),
        "include": lambda path: include(root, path),
        "figure_table": lambda: figure_table(root),
        "config_reference": config_reference,
        "rulegraph": lambda: rulegraph(root),
        "steps": _steps,
        "exists": lambda path: (root / path).exists(),
    }


def templates(root: Path) -> list[Path]:
    """Every page's template, relative to the templates' folder (``_name.j2``: a partial, included only)."""
    base = root / TEMPLATES
    return sorted(p.relative_to(base) for p in base.rglob("*.j2") if not p.name.startswith("_"))


def render(root: Path) -> dict[Path, str]:
    """Every generated page's text, by its path relative to the root."""
    import jinja2

    root = Path(root)
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(root / TEMPLATES), undefined=jinja2.StrictUndefined,
                             keep_trailing_newline=True, autoescape=False)
    ctx = context(root)
    return {t.with_suffix(""): env.get_template(t.as_posix()).render(**ctx) for t in templates(root)}


def write(root: Path) -> list[Path]:
    """Write every generated page; returns those whose text changed."""
    changed = []
    for path, text in render(root).items():
        target = Path(root) / path
        if not target.exists() or target.read_text() != text:
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(text)
            changed.append(path)
    return changed


def check(root: Path) -> list[Path]:
    """The generated pages whose committed text differs from their render (empty: all current)."""
    return [p for p, text in render(root).items()
            if not (Path(root) / p).exists() or (Path(root) / p).read_text() != text]
