"""CI: every paper figure of a scale exists as a valid, non-empty PDF (with its PNG), every base table as a non-empty file."""

from __future__ import annotations

import sys
from pathlib import Path

from guardrl.config import BASE_VARIANT
from guardrl.figures import FIGURES
from guardrl.layout import VARIANT_TABLES, Layout

#: The figures every scale with the paper's four methods makes (part of ``all``, one per row).
PAPER_FIGURES = [f.name for f in FIGURES if f.when == "always"]


def main(scale: str) -> int:
    bad = []
    for name in PAPER_FIGURES:
        pdf = Path(Layout(scale).figure(name))
        png = pdf.with_suffix(".png")
        data = pdf.read_bytes() if pdf.exists() else b""
        if not (data.startswith(b"%PDF-") and b"%%EOF" in data[-1024:] and len(data) > 2000):
            bad.append(f"{pdf}: missing or not a valid PDF ({len(data)} bytes)")
        if not (png.exists() and png.read_bytes().startswith(b"\x89PNG")):
            bad.append(f"{png}: missing or not a PNG")
    for table in VARIANT_TABLES:
        path = Path(Layout(scale).table(BASE_VARIANT, table))
        if not path.exists() or path.stat().st_size < 100:
            bad.append(f"{path}: missing or empty")
    for line in bad:
        print("FAIL", line)
    print(f"checked {len(PAPER_FIGURES)} figures and {len(VARIANT_TABLES)} tables of scale {scale!r}: {len(bad)} problems")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "smoke"))
