"""numba kernels (see ``nprcli.jit``): each module imports numba at its top and is imported
only through ``nprcli.jit.kernels``. Every kernel returns exactly what the numpy code it
stands in for returns; ``tests/test_kernels*.py`` check each against it."""
