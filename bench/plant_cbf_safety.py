"""Does the CBF filter, designed on the unicycle, keep the skid-steer plant out of collision?

    python bench/plant_cbf_safety.py [--starts 100]

A policy that steers straight at the obstacle (the worst case for the filter) runs w/ CBF on
the plant from --starts random scenarios (the env's resets), 400 steps each, the robot free
to leave the arena. Prints the collision rate and the smallest clearance (distance to the
obstacle minus the collision distance; negative is a collision) for the Limo plant as
specified, with each effect switched off in turn, and with each effect made harsher, so
that one can see which effect eats the margin and when it runs out.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from guardrl.config import Config
from guardrl.front_page import steer_at_obstacle
from guardrl.rollout import Scenes
from guardrl.sim2real import plant_rollout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--starts", type=int, default=100)
    args = parser.parse_args()
    cfg = Config()
    scenes = Scenes.drawn(cfg.env, cfg.cbf, range(args.starts))
    limo = cfg.robot
    cases = [("Limo plant (as specified)", limo, cfg.cbf)]
    cases += [(f"  without {e}", limo.without(e), cfg.cbf) for e in ("latency", "lag", "slip", "noise")]
    cases += [("  unicycle (all effects off)", limo.ideal(), cfg.cbf)]
    cases += [(f"  latency {k} periods", replace(limo, latency_steps=k), cfg.cbf) for k in (3, 5, 8)]
    cases += [(f"  motor lag tau {t} s", replace(limo, motor_tau=t), cfg.cbf) for t in (0.3, 1.0)]
    cases += [(f"  ICR expansion {c}", replace(limo, icr_expansion=c), cfg.cbf) for c in (2.5, 4.0)]
    cases += [(f"  pose noise {s} m", replace(limo, pose_noise_xy=s), cfg.cbf) for s in (0.01, 0.03)]
    cases += [("  latency 8 periods, delta 0.65", replace(limo, latency_steps=8), replace(cfg.cbf, delta=0.65))]
    cases += [("  latency 8 periods, gamma 0.3", replace(limo, latency_steps=8), replace(cfg.cbf, gamma=0.3))]
    print(f"{'plant':<34} {'collisions':>10} {'min clearance (m)':>18}")
    for name, robot, cbf in cases:
        run_cfg = replace(cfg, cbf=cbf, robot=robot)
        run = plant_rollout(steer_at_obstacle, run_cfg, scenes, "with_cbf", max_steps=400, stop_on_exit=False)
        clearance = min(np.min(np.linalg.norm(run.poses(k)[:, :2] - scenes.obstacles[k], axis=1))
                        for k in range(len(scenes))) - cfg.env.collision_distance
        print(f"{name:<34} {int(run.ever(run.in_collision).sum()):>4}/{args.starts:<5} {clearance:>18.4f}")


if __name__ == "__main__":
    main()
