"""agent.learn() of the paper's method with this sum tree against another version of sumtree.py.

    git show 953c475:sumtree.py > /tmp/sumtree_old.py     # e.g. the version with the prefix jump
    python benchmarks/ab_sumtree.py /tmp/sumtree_old.py

Both agents are copies of one filled agent (same parameters, same memory, same tree values), and
their learning steps are timed in turn, 50 calls a block, so that the machine's drift hits both
alike. Prints the median microseconds per call of each and their ratio.
"""

import copy
import importlib.util
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as train.py: tiny matrices, no BLAS threads

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from speed import full_agent, interleaved


def main():
    if len(sys.argv) != 2 or not Path(sys.argv[1]).is_file():
        sys.exit("usage: python benchmarks/ab_sumtree.py OTHER_SUMTREE.py")
    spec = importlib.util.spec_from_file_location("other_sumtree", sys.argv[1])
    other = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(other)
    agent = full_agent("dueling")
    ours, theirs = copy.deepcopy(agent), copy.deepcopy(agent)  # copies alike, memory alike
    tree = other.SumTree(ours.memory.tree.capacity)
    tree.nodes[:] = ours.memory.tree.nodes
    theirs.memory.tree = tree
    t = interleaved({"this": ours.learn, "other": theirs.learn}, number=50, repeats=25)
    print(f"learn(), dueling + PER: this sumtree.py {t['this'] * 1e6:.0f} us, "
          f"{sys.argv[1]} {t['other'] * 1e6:.0f} us: {t['this'] / t['other']:.3f}x")  # fmt: skip


if __name__ == "__main__":
    main()
