# Runs recorded on a robot (or on the simulated Limo): the trajectory figure and the sim2real
# table from the bags under recordings/<scale>/ (ROS 1 or ROS 2; docs/robot.md).
# Not part of `all`: a user with recordings asks for figures/traj_robot.pdf.

job("robot_table",
    input={"recordings": recording_files(RECORDINGS),
           "policies": [policy_file(owner("train", BASE), m, VCFG[BASE].trajectories.seed) for m in METHOD_NAMES]},
    output={"traj": table(BASE, T.traj_robot), "csv": table(BASE, T.robot_gap), "md": table(BASE, T.robot_gap_md)},
    at=BASE,
    params={"cfg": decided(BASE, "robot_table"), "methods": METHOD_NAMES},
    mem_mb=1500, runtime=10)
