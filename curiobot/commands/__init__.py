"""The commands of ``curiobot``: sets (``up``, ``down``, ``status``), a service, the tutor,
``topic``, ``report``, ``secure``, ``chaos``, and what they share (flags, ports, the
supervisor link, traces).
"""
