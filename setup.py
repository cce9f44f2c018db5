"""Build of the optional C extension `velscale.scaling._cstep` (the rest is in pyproject.toml).

``optional=True``: without a C compiler the install still succeeds and `VelocityScaler.step` uses
its Numba call path (same results, slower per call).
"""

import numpy
from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "velscale.scaling._cstep",
            ["src/velscale/scaling/_cstep.c"],
            include_dirs=[numpy.get_include()],
            optional=True,
        )
    ]
)
