"""Write ``tests/data/recipe_paper_130e2ce.npz``: the synthetic job's results at 130e2ce.

Run from the repository root with the old commit's package first on the path (the
command is in ``tests/test_recipes.py``)::

    git worktree add ../h25-130e2ce 130e2ce
    PYTHONPATH=../h25-130e2ce/src:tests python tests/data/make_recipe_paper_130e2ce.py

It stores the coupled responses (``S1_1`` …), the multipliers (``lam``) and the IRFs
(``irf_S1``, ``irf_S2``) of ``run_job`` on ``recipe_files.write_files`` (no recipe key:
the only behaviour 130e2ce had, the paper's settings).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from pyibs.job import load_job, run_job
from recipe_files import write_files

OUT = Path(__file__).with_name("recipe_paper_130e2ce.npz")


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        result = run_job(load_job(write_files(folder)), write=False)
    arrays = {k.replace(":", "_"): y for k, y in result.coupled.responses.items()}
    arrays["lam"] = result.coupled.interface_forces
    arrays.update({f"irf_{k}": h.data for k, h in sorted(result.irfs.items())})
    np.savez_compressed(OUT, **arrays)
    print(f"wrote {OUT}: {sorted(arrays)}")


if __name__ == "__main__":
    main()
