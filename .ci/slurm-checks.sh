#!/usr/bin/env bash
# CI, inside .ci/slurm-local.sh: the smoke scale through SLURM, compared with the local run
# (whose outputs REF holds), every job's SLURM log, and a job that fails on purpose.
set -euo pipefail
REF=${1:?usage: slurm-checks.sh REFERENCE_DIR}
local_flags=(--slurm-no-account --slurm-status-command squeue --slurm-init-seconds-before-status-checks 2
             --seconds-between-status-checks 2)

echo "== smoke through SLURM"
rm -rf results/smoke figures/smoke .snakemake/slurm_logs
.venv/bin/snakemake --profile workflow/profiles/slurm "${local_flags[@]}" --config scale=smoke
.venv/bin/python .ci/check_figures.py smoke
.venv/bin/python .ci/compare_runs.py "$REF" smoke

echo "== every job went through sbatch"
rules=$(.venv/bin/snakemake -n --forceall --quiet rules --config scale=smoke 2>/dev/null \
        | awk '/^job +count/ {on=1; next} on && NF == 2 && $2 ~ /^[0-9]+$/ && $1 != "total" && $1 != "all" {print $1}' | sort -u)
missing=0
for rule in $rules; do
  if ! ls .snakemake/slurm_logs/rule_"$rule"/*.log >/dev/null 2>&1 \
     && ! find .snakemake/slurm_logs/rule_"$rule" -name '*.log' 2>/dev/null | grep -q .; then
    echo "FAIL no SLURM log for rule $rule"; missing=1
  fi
done
[ "$missing" = 0 ] && echo "SLURM logs found for: $(echo $rules | tr '\n' ' ')"
[ "$missing" = 0 ]

echo "== a failing job is reported as failed, with its log"
work=$(mktemp -d)
cp .ci/slurm-fail/Snakefile "$work/"
set +e
(cd "$work" && timeout 600 "$OLDPWD/.venv/bin/snakemake" --profile "$OLDPWD/workflow/profiles/slurm" \
   "${local_flags[@]}" > "$work/out.log" 2>&1)
status=$?
set -e
if [ "$status" = 0 ] || [ "$status" = 124 ] || ! grep -q "Error in rule fails" "$work/out.log" \
   || ! grep -q "slurm_logs/rule_fails/" "$work/out.log"; then
  echo "FAIL the failing job was not reported (exit $status)"; tail -30 "$work/out.log"; exit 1
fi
echo "reported: $(grep -m1 -A0 'slurm_logs/rule_fails/' "$work/out.log" | sed 's/^ *//')"
