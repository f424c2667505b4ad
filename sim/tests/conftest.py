# Before numpy is first imported: bumper_sim pins OpenBLAS's kernels (bumper_sim/__init__.py).
import bumper_sim  # noqa: F401
