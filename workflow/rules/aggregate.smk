# Tables of one variant, over its methods and seeds (from the evaluations it owns or shares).

job("aggregate_eval",
    input=[lambda wc: per_seed(lambda m, s: eval_csv(owner("evaluate", wc.variant), m, s))],
    output={"runs": table("{variant}", T.eval_runs),
            "summary": table("{variant}", T.eval_summary),
            "final": table("{variant}", T.final_summary),
            "final_md": table("{variant}", T.final_summary_md)},
    at="{variant}", mem_mb=2000, runtime=15)

job("aggregate_values",
    input=[lambda wc: per_seed(lambda m, s: values_csv(owner("values", wc.variant), m, s), methods=[wc.method])],
    output=[table("{variant}", T.values)],
    at="{variant}", each="aggregate_values/{method}")

job("trajectory_table",
    input=[lambda wc: [trajectory_csv(owner("trajectories", wc.variant), wc.mode, m) for m in METHOD_NAMES]],
    output=[table("{variant}", T.traj)],
    at="{variant}", each="trajectory_table_{mode}", script_name="concat_tables")

job("sim2real_gap",
    input=[table("{variant}", T.traj_without_cbf), table("{variant}", T.traj_with_cbf)],
    output={"csv": table("{variant}", T.sim2real_gap), "md": table("{variant}", T.sim2real_gap_md)},
    at="{variant}")
