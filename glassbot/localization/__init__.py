"""Localisation: scan-to-map matching against the mapper's confirmed obstacles, and the pose estimate
(odometry corrected by it) the daemon maps and drives with."""

from glassbot.localization.estimator import Located, PoseEstimator, State
from glassbot.localization.field import MatchMap
from glassbot.localization.matcher import Glass, Match, ScanPoints, Window, match

__all__ = ["Glass", "Located", "Match", "MatchMap", "PoseEstimator", "ScanPoints", "State", "Window", "match"]
