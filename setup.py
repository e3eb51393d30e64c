"""Only the C extension list lives here; everything else is in pyproject.toml."""
import numpy as np
from setuptools import Extension, setup

SOURCES = ["_core_module.c", "shape.c", "p2g.c", "g2p.c", "constitutive.c", "grid.c", "boxes.c", "sort.c",
           "pressure.c", "step.c", "cloud.c", "obstacle.c",
           "fluidity.c", "xpic.c", "depth.c"]

setup(
    ext_modules=[
        Extension(
            "mpm._core",
            sources=[f"mpm/src/{name}" for name in SOURCES],
            include_dirs=[np.get_include(), "mpm/src"],
            define_macros=[("NPY_NO_DEPRECATED_API", "NPY_1_7_API_VERSION")],
            extra_compile_args=["-O3", "-fopenmp", "-std=c99", "-march=x86-64-v2",
                                "-fno-math-errno"],
            extra_link_args=["-fopenmp"],
        )
    ]
)
