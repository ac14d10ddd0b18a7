"""Robot models other than the training unicycle: the "real" plants of the sim2real runs."""

from guardrl.robots.skid_steer import SkidSteerParams, SkidSteerPlant

__all__ = ["SkidSteerParams", "SkidSteerPlant"]
