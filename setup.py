"""Builds the world's small C ray-casting kernel; everything else is in pyproject.toml."""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension("curiobot.services.world._raykernel", ["services/world/_raykernel.c"], extra_compile_args=["-O2"]),
    ]
)
