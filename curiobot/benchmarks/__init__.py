"""Benchmarks: commands that print figures (``curiobot bench NAME``, ``make bench``), and the
relays, flooders and sessions they run as processes of their own.
"""
