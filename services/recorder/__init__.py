"""The recorder: the only writer of a run's .rrd (DESIGN §9)."""
