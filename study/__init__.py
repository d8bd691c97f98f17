"""What measures the method, beneath the paper's modules: the comparison, its statistics, tables
and figures, a run's files, checkpoints and the command-line helpers.

The paper's modules (env, sumtree, network, agent, loop, plots) never import this package;
train.py does, for a run's files and flags, and loads study.compare only for --compare.
experiments/ and benchmarks/ build on both floors.
"""
