"""Beyond the paper: what its section V names as future work, and the step after one map.

- sea.py: a dynamic sea (vessels on lanes, one-way streams, currents, an optional STAY) on top of
  a static map, and its text format;
- plan.py: a sea's exact optimum in time (time-expanded search, value iteration) and the judge
  of a greedy policy against it;
- colreg.py: the rules of the road on a sea (COLREG Rules 14, 15 and 17) as forbidden moves;
- charts.py: one agent for many charts, each episode on a chart of its own.

The paper's modules at the top level import nothing from here; these build on env.py.

    from beyond.sea import Sea
    sea = Sea.from_file("maps/seas/harbour_12.txt")
"""
