"""Builds the world's small C ray-casting kernel; everything else is in pyproject.toml.

The kernel uses only CPython's stable ABI (3.11's: buffers are in it from then on), so one
wheel, tagged ``abi3``, serves every CPython from 3.11 on. It is optional: without a C
compiler the build says so and goes on, and the world casts its rays with numpy instead
(``services/world/raycast.py``; 4-5 times slower), with the same readings.
"""

import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

LIMITED_API = "cp311"
"""the oldest CPython whose stable ABI the kernel is built against."""


class OptionalBuildExt(build_ext):
    """build_ext that warns and goes on when the kernel cannot be compiled."""

    def run(self):
        try:
            super().run()
        except Exception as exc:  # no compiler at all (setuptools raises several kinds)
            self._skipped(exc)

    def build_extension(self, ext):
        try:
            super().build_extension(ext)
        except Exception as exc:  # the compiler failed on it
            self._skipped(exc)

    def _skipped(self, exc):
        print(
            f"warning: curiobot's C ray-casting kernel was not built ({type(exc).__name__}: {exc}); "
            "the world casts its rays with numpy instead (the same readings, 4-5 times slower)",
            file=sys.stderr,
        )


setup(
    ext_modules=[
        Extension(
            "curiobot.services.world._raykernel",
            ["services/world/_raykernel.c"],
            extra_compile_args=["-O2"],
            define_macros=[("Py_LIMITED_API", "0x030B0000")],
            py_limited_api=True,
        )
    ],
    cmdclass={"build_ext": OptionalBuildExt},
    options={"bdist_wheel": {"py_limited_api": LIMITED_API}},
)
