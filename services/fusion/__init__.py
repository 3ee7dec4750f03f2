"""Sensor fusion: raw readings -> the paper's 25-d S(t) in [0,1] and salient events."""
