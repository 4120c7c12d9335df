"""Design sweeps (``auvctl sweep``): the design points, their numbers, the Pareto fronts.

- :mod:`~auvctl.sweep.points`: the parameters of the spec's ``sweep`` section, the design
  points they make (a grid, or a Latin hypercube sample), each point's overrides;
- :mod:`~auvctl.sweep.metrics`: the objectives and constraints a sweep may name, read from a
  row of :func:`auvctl.stages.variant_numbers.folder_rows`;
- :mod:`~auvctl.sweep.pareto`: non-dominated points, Spearman rank correlation (pure maths);
- :mod:`~auvctl.stages.sweep`: runs each point through the pipeline (as a study variant) and
  writes ``sweep.yaml``.
"""
