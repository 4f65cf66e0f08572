"""The compiled map's integration settings, importable without numba.

`analysis.mesh.build.model_hash` needs them to check a mesh against the current code, and a command
that only reads a mesh (`fivelink analyze`) should not pay for compiling machinery it never
runs. The methods themselves are in `fast.integrate`; their accuracy per step is in
`fast.stepmap`'s docstring.
"""
DEFAULT_METHOD = "multirate"
DEFAULT_STEPS = {"rk4": 5e-4, "multirate": 6e-3}  # s, each method's default step (`fast.stepmap`)
DEFAULT_H = DEFAULT_STEPS[DEFAULT_METHOD]  # s, the default method's step (in `analysis.mesh.build.model_hash`)
KERNEL_VERSION = f"2-{DEFAULT_METHOD}"  # in `analysis.mesh.build.model_hash`: bump when results change
