"""What the safe distance costs on the Imazu suite, exactly (no training): per case, for a safe
distance of 1 and of 2 cells, the start phases that have a route but no compliant one, and the
mean over the start phases of T*_COLREG - T*.

    python experiments/colreg_safe.py            # maps/seas/imazu/*.txt
"""

import glob
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from beyond.sea import Sea  # noqa: E402


def main(paths):
    for path in paths:
        out = [Path(path).stem[:2]]
        for safe in (1, 2):
            t0 = time.perf_counter()
            ref = Sea.from_file(path, rules="colreg", safe=safe).reference()
            lost = [int(p) for p in ref.free_phases if p not in ref.s_phases]
            cost = (ref.t_star_from_s - ref.t_free_from_s)[ref.s_phases].mean()
            out.append(f"safe {safe}: lost phases {lost}, T*_COLREG - T* {cost:.2f}, "
                       f"{ref.n_states} states, {time.perf_counter() - t0:.1f} s")  # fmt: skip
        print(" | ".join(out), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:] or sorted(glob.glob("maps/seas/imazu/*.txt")))
