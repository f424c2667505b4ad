"""bumper's ground-truth world: MuJoCo scenarios of the seed's experiments (see sim/README.md).

Importing the package pins OpenBLAS (numpy's BLAS and LAPACK: the trot controller's
`np.linalg.solve`) to its Haswell kernels on any x86-64 CPU with AVX2 and FMA, unless
`OPENBLAS_CORETYPE` is already set. OpenBLAS otherwise picks kernels by CPU (SkylakeX on an
AVX-512 Xeon, Haswell ones on an AMD EPYC), whose sums round differently; the trot amplifies the
last bits, so the same seed gave different trot logs on the two machines. It must happen before
numpy is first imported: `python -m bumper_sim` imports this package first; the tests import it
in their conftest.
"""
import os as _os
import sys as _sys


def _pin_blas_kernels() -> None:
    if "OPENBLAS_CORETYPE" in _os.environ:
        return
    try:
        with open("/proc/cpuinfo") as f:
            flags = next((line.split() for line in f if line.startswith("flags")), [])
    except OSError:
        return
    if {"avx2", "fma"} <= set(flags):
        _os.environ["OPENBLAS_CORETYPE"] = "Haswell"
        if "numpy" in _sys.modules:
            import warnings

            warnings.warn("bumper_sim imported after numpy: OpenBLAS's kernels are not pinned, so "
                          "the trot logs may differ from another CPU's", stacklevel=2)


_pin_blas_kernels()
