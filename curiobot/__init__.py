"""curiobot, the program: the ``curiobot`` command, the service registry, runs, sets and experiments.

The top floor of three: ``curiobot`` imports the services (``services/NAME``), a
service imports only ``shared``, and ``shared`` imports neither.
"""
