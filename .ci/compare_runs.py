"""CI: are two runs of the same scale the same, file for file?

    python .ci/compare_runs.py REFERENCE_DIR SCALE

REFERENCE_DIR holds copies of ``results/<SCALE>/base/{tables,eval,values,trajectories}`` and
of the scale's figure folder from a first run; the current ones must be byte-identical (same config and seeds,
same numbers; the figures carry no creation date).
"""

from __future__ import annotations

import filecmp
import sys
from pathlib import Path

from guardrl.config import BASE_VARIANT
from guardrl.layout import Layout

FOLDERS = ("tables", "eval", "values", "trajectories")


def files(root: Path, figures: bool = False) -> set[Path]:
    found = {p.relative_to(root) for p in root.rglob("*") if p.is_file()}
    return {p for p in found if p.suffix in (".pdf", ".png")} if figures else found


def main(reference: str, scale: str) -> int:
    ref = Path(reference)
    pairs = [(ref / "figures", Path(Layout(scale).figures))] + [(ref / f, Path(Layout(scale).variant(BASE_VARIANT)) / f)
                                                             for f in FOLDERS]
    problems, compared = [], 0
    for a, b in pairs:
        fa, fb = files(a, a.name == "figures"), files(b, b.name == "figures")
        for missing in sorted(fa ^ fb):
            problems.append(f"only in {'reference' if missing in fa else 'this run'}: {b / missing}")
        for rel in sorted(fa & fb):
            compared += 1
            if not filecmp.cmp(a / rel, b / rel, shallow=False):
                problems.append(f"differs: {b / rel}")
    for line in problems:
        print("FAIL", line)
    print(f"compared {compared} files with {reference}: {len(problems)} problems")
    return 1 if problems or compared == 0 else 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:3]))
