"""CI: every figure of the DAG exists as a valid, non-empty PDF (with its PNG), every table as a non-empty CSV."""

from __future__ import annotations

import sys
from pathlib import Path

FIGURES = ["rew_ep_length", "value_func", "value_func_all", "traj", "traj_cbf", "unicycle", "front_page",
           "claims_budget"]
TABLES = ["eval_runs.csv", "eval_summary.csv", "final_summary.csv", "final_summary.md", "sim2real_gap.csv", "sim2real_gap.md",
          "claims.csv", "claims.md", "claims_by_budget.csv"]


def main(scale: str) -> int:
    bad = []
    for name in FIGURES:
        pdf, png = Path("figures") / f"{name}.pdf", Path("figures") / f"{name}.png"
        data = pdf.read_bytes() if pdf.exists() else b""
        if not (data.startswith(b"%PDF-") and b"%%EOF" in data[-1024:] and len(data) > 2000):
            bad.append(f"{pdf}: missing or not a valid PDF ({len(data)} bytes)")
        if not (png.exists() and png.read_bytes().startswith(b"\x89PNG")):
            bad.append(f"{png}: missing or not a PNG")
    for table in TABLES:
        path = Path("results") / scale / "tables" / table
        if not path.exists() or path.stat().st_size < 100:
            bad.append(f"{path}: missing or empty")
    for line in bad:
        print("FAIL", line)
    print(f"checked {len(FIGURES)} figures and {len(TABLES)} tables of scale {scale!r}: {len(bad)} problems")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "smoke"))
