"""Perception from a scenario's LiDAR window (people detection and tracking)."""
