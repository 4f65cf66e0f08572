"""Run the notebooks and keep what they print and draw.

    .venv/bin/python scripts/run_notebooks.py [--out out/notebooks] [--small] [NOTEBOOK ...]

Each notebook (default: all of notebooks/) is executed top to bottom in a fresh kernel and
written, with its outputs, to OUT/NAME.ipynb (open it in JupyterLab or VS Code, or read it on
GitHub); the figures it saves go to OUT/NAME_files/ (its FIVELINK_NB_OUT). The committed
notebooks are not touched (they stay without outputs). --small runs the sizes of the tests
(FIVELINK_NB_SMALL=1, about a minute for all three).

The kernel's messages are encrypted (CurveZMQ keys provisioned by the kernel manager,
jupyter_client's ``KernelManager.transport_encryption = "auto"``, which ipykernel's kernelspec
supports); without it ipykernel >= 7.4 warns "Kernel is running over TCP without encryption".
Where pyzmq has no CurveZMQ, the kernel talks over local IPC sockets instead (POSIX).
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def kernel_config():
    """The traitlets config of the kernel manager: encrypted TCP, else IPC (see the docstring)."""
    import zmq
    from traitlets.config import Config
    config = Config()
    if zmq.has("curve"):
        config.KernelManager.transport_encryption = "auto"
    elif os.name == "posix":
        config.KernelManager.transport = "ipc"
    return config


def run_notebook(path, out, small: bool = False, cwd=None, figures=None, timeout: int = 1800):
    """Execute the notebook `path` and return it with its outputs (an nbformat node); written to
    `out`/NAME.ipynb when `out` is given. Its figures go to `figures` (default `out`/NAME_files;
    None without `out`: the notebook's own temporary folder). `cwd`: the kernel's working
    directory (default `out`, else the notebook's folder)."""
    import nbformat
    from nbclient import NotebookClient
    path = Path(path)
    nb = nbformat.read(path, as_version=4)
    if out is not None:
        out = Path(out).resolve()  # the kernel runs in `out`: a relative FIVELINK_NB_OUT would nest in it
        out.mkdir(parents=True, exist_ok=True)
        figures = out / f"{path.stem}_files" if figures is None else figures
    env = {"FIVELINK_NB_SMALL": "1" if small else "0"}
    if figures is not None:
        env["FIVELINK_NB_OUT"] = str(figures)
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)  # the kernel inherits this process's environment
    if figures is None:
        os.environ.pop("FIVELINK_NB_OUT", None)
    try:
        where = str(cwd or out or path.parent)
        NotebookClient(nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": where}},
                       config=kernel_config()).execute()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    if out is not None:
        nbformat.write(nb, out / path.name)
    return nb


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("notebooks", nargs="*", metavar="NOTEBOOK", help="notebooks to run (default: notebooks/*.ipynb)")
    ap.add_argument("--out", default="out/notebooks", help="where the executed notebooks and their figures go")
    ap.add_argument("--small", action="store_true", help="the tests' sizes (FIVELINK_NB_SMALL=1)")
    args = ap.parse_args(argv)
    for path in args.notebooks or NOTEBOOKS:
        nb = run_notebook(path, args.out, small=args.small)
        errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
                  if o.get("output_type") == "error"]
        print(f"wrote {Path(args.out) / Path(path).name}" + (" (with errors)" if errors else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
