"""The documentation: generated pages current, the README a one-screen guide, the config reference
complete, the scale files pointing at pages that exist, and (slow) the site's strict build."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from dataclasses import fields
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

from guardrl import docs

ROOT = Path(__file__).resolve().parents[1]

TWO_COMMANDS = ["bash scripts/setup-env.sh && .venv/bin/snakemake -c2",
                "bash scripts/setup-env.sh && .venv/bin/python -m pytest"]


def test_every_generated_page_matches_its_render():
    stale = docs.check(ROOT)
    assert not stale, f"{[str(p) for p in stale]} differ from their render: run '.venv/bin/guardrl docs'"


@pytest.fixture(scope="module")
def graph() -> str:
    return docs.rulegraph(ROOT)


def _copy(tmp_path: Path) -> Path:
    for name in ("docs", "workflow/config", "bench/results"):
        shutil.copytree(ROOT / name, tmp_path / name)
    shutil.copy(ROOT / "README.md", tmp_path / "README.md")
    return tmp_path


@pytest.mark.parametrize("table, page", [("docs/figures/budget_sweep.csv", "docs/results/budget.md"),
                                         ("docs/figures/workstation/claims.md", "docs/results/workstation.md")])
def test_one_changed_number_in_a_published_table_fails_the_check(tmp_path, monkeypatch, graph, table, page):
    root = _copy(tmp_path)
    monkeypatch.setattr(docs, "rulegraph", lambda _root: graph)
    assert docs.check(root) == []
    text = (root / table).read_text()
    number = re.search(r"(?<![\w.])(-?\d+\.\d{2,})", text.split("\n", 2)[2])  # a value in a data row
    assert number, table
    at = len(text.split("\n", 2)[0]) + len(text.split("\n", 2)[1]) + 2 + number.start(1)
    (root / table).write_text(text[:at] + "7" + text[at + 1:])
    assert Path(page) in docs.check(root)
    docs.write(root)
    assert docs.check(root) == []


def test_a_hand_edited_number_in_a_generated_page_fails_the_check(tmp_path, monkeypatch, graph):
    root = _copy(tmp_path)
    monkeypatch.setattr(docs, "rulegraph", lambda _root: graph)
    readme = (root / "README.md").read_text()
    (root / "README.md").write_text(readme.replace("| **reproduced** |", "| **inconclusive** |", 1))
    assert docs.check(root) == [Path("README.md")]


def test_the_readme_is_a_one_screen_guide_with_the_two_commands():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 250
    section = readme.split("## Two commands", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```bash\n(.*?)\n```", section, flags=re.S)
    assert blocks == TWO_COMMANDS
    prose = re.sub(r"```bash\n.*?\n```", "", section, flags=re.S).split()
    assert len(prose) <= 30  # nothing else in that section but their two labels
    assert not re.search(r"\b[0-9a-f]{7}\b`", readme)  # no commit hashes


def test_the_headline_gives_each_finding_at_its_longest_judged_t():
    lines = docs.headline(ROOT).splitlines()[2:]
    assert len(lines) == 17
    row = next(line for line in lines if line.startswith("| F4b |"))
    assert "| 1M |" in row and "results/budget.md" in row
    row = next(line for line in lines if line.startswith("| F1a |"))  # SAC: not trained past 280k
    assert "| 280k |" in row and "results/workstation.md" in row


def test_the_config_reference_documents_every_field_and_agrees_with_the_schema():
    from guardrl.config import schema

    full = schema()
    for key, cls in docs.config_sections():
        documented = docs._attribute_docs(cls)
        props = full["properties"][key]["properties"]
        names = {f.name for f in fields(cls) if f.init}
        assert names - set(documented) == set(), f"{key}: fields without a docstring"
        assert names == set(props), f"{key}: dataclass {sorted(names - set(props))} vs schema {sorted(set(props) - names)}"
    reference = docs.config_reference()
    assert "`train.total_steps`" in reference and "`env.dt` | `0.1` | > 0 |" in reference


def test_the_scale_files_point_only_at_pages_that_exist():
    pointed = []
    for path in sorted((ROOT / "workflow/config").glob("*.yaml")):
        comments = "\n".join(line for line in path.read_text().splitlines() if line.lstrip().startswith("#"))
        assert not re.search(r"README\s*[\"',]", comments), f"{path.name} points at a README section"
        pointed += [(path.name, p) for p in re.findall(r"docs/[\w./-]+\.md", comments)]
    assert pointed
    missing = [(name, p) for name, p in pointed if not (ROOT / p).exists()]
    assert not missing


class _Links(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for name, value in attrs:
            if value and ((tag == "a" and name == "href") or (tag == "img" and name == "src")):
                self.links.append(value)


@pytest.mark.slow
def test_the_site_builds_strictly_and_every_local_link_and_image_resolves(tmp_path):
    site = tmp_path / "site"
    mkdocs = Path(sys.executable).with_name("mkdocs")
    res = subprocess.run([str(mkdocs), "build", "--strict", "--site-dir", str(site)], cwd=ROOT, capture_output=True,
                         text=True, timeout=600, env={"NO_MKDOCS_2_WARNING": "1", "PATH": "/usr/bin:/bin"})
    assert res.returncode == 0, res.stdout + res.stderr
    broken, images = [], 0
    for page in site.rglob("*.html"):
        if page.name == "404.html":  # absolute links by design (it is served from any path)
            continue
        parser = _Links()
        parser.feed(page.read_text())
        for link in parser.links:
            url = urlparse(link)
            if url.scheme or url.netloc or not url.path:
                continue
            target = (page.parent / unquote(url.path)).resolve()
            if target.is_dir():
                target = target / "index.html"
            images += link.endswith(".png")
            if not target.exists():
                broken.append(f"{page.relative_to(site)} -> {link}")
    assert not broken, broken[:10]
    assert images >= 20  # every results page shows its figures
    assert (site / "results/budget/index.html").exists() and "mermaid" in (site / "pipeline/index.html").read_text()


@pytest.mark.parametrize("scale", ["laptop", "workstation", "ablation", "budget"])
def test_each_results_page_names_the_networks_its_scale_trains(scale):
    """A results page says which network size judged its verdicts (issue 42): the one its scale's
    config resolves to, every variant included, and not the paper's."""
    from guardrl.config_loader import load_config
    from guardrl.layout import scale_file

    cfg = load_config(scale_file(scale, ROOT))
    sizes = {tuple(cfg.variant(v).sac.net_arch) for v in cfg.variant_names()}
    page = (ROOT / "docs" / "results" / f"{scale}.md").read_text()
    named = re.findall(r"^Networks: \[([\d, ]+)\]", page, re.M)
    assert len(named) == 1 and sizes == {tuple(int(n) for n in named[0].split(","))}, (scale, sizes, named)
    assert sizes != {(256, 256)}


def test_the_budget_sweep_along_t_has_a_column_per_point_and_each_cell_from_its_row():
    import pandas as pd

    table = pd.read_csv(ROOT / "docs" / "figures" / "budget_sweep.csv")
    text = docs.sweep_trend(ROOT)
    lines = [line for line in text.splitlines() if line.startswith("| F")]
    points = docs.budget_variants(ROOT)
    assert [v for v, _ in points] == list(dict.fromkeys(table.sort_values("total_steps")["variant"]))
    judged = set(table.loc[table["verdict"] != "not computed", "id"])
    assert {line.split(" | ")[0].strip("| ") for line in lines} == judged  # no row for a rule no point judged
    cells = table.set_index(["variant", "id"])
    for line in lines:
        cid, *row = [c.strip() for c in line.strip("|").split("|")]
        assert len(row) == len(points)
        for (variant, _), cell in zip(points, row):
            r = cells.loc[(variant, cid)]
            assert cell.strip("*").endswith({"reproduced": "R", "not reproduced": "NR", "inconclusive": "inc",
                                              "not computed": "not computed"}[r["verdict"]])
            assert cell.startswith("**") == (r["verdict"] == "reproduced")
            assert docs.interval_text(r) in cell
    for label in set(table["rules"]):
        assert label in text  # every round that judged a point is named


def test_an_ablation_cell_is_its_row_of_the_published_table_and_a_missing_one_is_named(tmp_path):
    import pandas as pd

    path = tmp_path / "docs" / "figures" / "ablation" / "ablation.csv"
    path.parent.mkdir(parents=True)
    pd.DataFrame({"key": ["cbf.eps"] * 2, "value": [0.05, 0.1], "variant": ["base", "eps_0.1"],
                  "method": ["cbf_filter"] * 2, "metric": ["return_with_cbf"] * 2, "mean": [3.93, 2.67],
                  "ci_low": [2.27, 1.67], "ci_high": [5.4, 3.73], "n_seeds": [5, 5]}).to_csv(path, index=False)
    assert docs.ablation_cell(tmp_path, "eps_0.1", "cbf_filter", "return_with_cbf") == "2.67 [1.67, 3.73]"
    with pytest.raises(KeyError, match="variant 'eps_0.2'"):
        docs.ablation_cell(tmp_path, "eps_0.2", "cbf_filter", "return_with_cbf")


def test_the_sweeps_prose_cells_are_its_rows():
    import pandas as pd

    table = pd.read_csv(ROOT / "docs" / "figures" / "budget_sweep.csv").set_index(["variant", "id"])
    r = table.loc[("base", "F4b")]
    assert docs.sweep_cell(ROOT, "base", "F4b") == f"{docs.interval_text(r)}, {r['verdict']}"
    assert docs.sweep_cell(ROOT, "base", "F1a") == "not computed"
    values, _, steps = docs.sweep_values(ROOT, "F4b").partition(" at ")
    points = [v for v, _ in docs.budget_variants(ROOT) if table.loc[(v, "F4b"), "verdict"] != "not computed"]
    assert values.split(", ") == [f"{table.loc[(v, 'F4b'), 'value']:.3g}" for v in points]
    assert len(steps.split(", ")) == len(points)
    with pytest.raises(KeyError, match="rule 'F9'"):
        docs.sweep_cell(ROOT, "base", "F9")


@pytest.mark.parametrize("page, pub", [("laptop", "docs/figures"), ("workstation", "docs/figures/workstation")])
def test_a_scale_page_shows_the_reporting_and_provenance_once_they_are_published(tmp_path, monkeypatch, graph, page, pub):
    root = _copy(tmp_path)
    monkeypatch.setattr(docs, "rulegraph", lambda _root: graph)
    target = Path(f"docs/results/{page}.md")
    for name in ("reporting.md", "performance_profiles.png", "provenance.md"):  # a run not yet re-made
        (root / pub / name).unlink(missing_ok=True)
    before = docs.render(root)[target]
    assert "are not published for this run yet" in before and "performance_profiles.png" not in before
    (root / pub / "reporting.md").write_text("| method | IQM |\n| --- | --- |\n| cbf_decay | 8.25 |\n")
    (root / pub / "performance_profiles.png").write_bytes(b"png")
    (root / pub / "provenance.md").write_text("| method | seed |\n| --- | --- |\n| sac | 3 |\n")
    after = docs.render(root)[target]
    assert "| cbf_decay | 8.25 |" in after and "| sac | 3 |" in after
    assert "performance_profiles.png)" in after and "are not published for this run yet" not in after
    assert "\n\n\n" not in after  # the partial's sections keep single blank lines
